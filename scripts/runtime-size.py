#!/usr/bin/python3
"""How much a set of Debian packages adds to an image: the Depends/Pre-Depends closure (first
installable alternative, as `apt-get install --no-install-recommends` picks) and its summed
Installed-Size, in total and beyond a debian:12-slim-like base (the Priority: required
packages, apt, and their dependencies). Reads the local apt cache; needs no Docker.

    scripts/runtime-size.py [--list] PKG...
    scripts/runtime-size.py --runtime      # the packages of scripts/install-deps.sh --runtime
"""
import os
import subprocess
import sys

import apt_pkg


def closure(cache, depcache, names):
    """Names of the packages `names` pull in, themselves included."""
    seen = {}
    todo = list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        pkg = cache[name] if name in cache else None
        ver = depcache.get_candidate_ver(pkg) if pkg is not None else None
        if ver is None and pkg is not None and pkg.provides_list:  # a virtual package
            ver = pkg.provides_list[0][2]
            pkg = ver.parent_pkg
            name = pkg.name
            if name in seen:
                continue
        if ver is None:
            raise SystemExit(f"runtime-size: no installable version of {name}")
        seen[name] = ver
        for kind in ("PreDepends", "Depends"):
            for group in ver.depends_list.get(kind, []):
                # The first alternative that has a version (or a provider).
                for dep in group:
                    target = dep.target_pkg
                    if depcache.get_candidate_ver(target) is not None or target.provides_list:
                        todo.append(target.name)
                        break
    return seen


def base_set(cache, depcache):
    required = [p.name for p in cache.packages
                if depcache.get_candidate_ver(p) is not None
                and depcache.get_candidate_ver(p).priority == apt_pkg.PRI_REQUIRED]
    return set(closure(cache, depcache, required + ["apt"]))


def runtime_packages():
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "install-deps.sh")
    out = subprocess.run(["bash", script, "--print-runtime"], check=True, capture_output=True,
                         text=True).stdout
    return out.split()


def main(argv):
    show_list = "--list" in argv
    names = [a for a in argv if not a.startswith("--")]
    if "--runtime" in argv:
        names += runtime_packages()
    if not names:
        raise SystemExit(__doc__)
    apt_pkg.init()
    cache = apt_pkg.Cache(progress=None)
    depcache = apt_pkg.DepCache(cache)
    pulled = closure(cache, depcache, names)
    base = base_set(cache, depcache)
    kib = {n: v.installed_size // 1024 for n, v in pulled.items()}  # bytes -> KiB
    extra = {n: s for n, s in kib.items() if n not in base}
    if show_list:
        for n, s in sorted(extra.items(), key=lambda x: -x[1]):
            print(f"{s:>9} KiB  {n}")
    print(f"{len(names)} packages -> {len(pulled)} with dependencies, "
          f"{sum(kib.values()) / 1024:.1f} MiB installed; beyond the base: {len(extra)} "
          f"packages, {sum(extra.values()) / 1024:.1f} MiB")


if __name__ == "__main__":
    main(sys.argv[1:])
