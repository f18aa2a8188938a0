#!/usr/bin/python3
"""The Debian packages digmap's binaries load, and what a package set adds to an image.

    scripts/runtime-packages.py needed BINARY...   # packages of the binaries' NEEDED libraries
    scripts/runtime-packages.py size [--list] (PKG... | --runtime)

`needed` maps each binary's direct NEEDED shared libraries (readelf, resolved by ldd) to
their packages (dpkg -S), leaving out libc6, libgcc-s1 and libstdc++6 (every Debian image
has them: apt needs them); the rest of what they load comes with those packages'
dependencies. tests/deploy checks that scripts/install-deps.sh --runtime lists exactly these
for digmapd and digmap.

`size` sums Installed-Size over the packages' Depends/Pre-Depends closure (first
installable alternative, as `apt-get install --no-install-recommends` picks), in total and
beyond a debian:12-slim-like base (Priority: required packages, apt, and their
dependencies); --runtime: the list of scripts/install-deps.sh --runtime; --list: each package
beyond the base with its size. Reads the local apt cache (python3-apt); needs no Docker.
"""
import os
import re
import subprocess
import sys

IN_EVERY_IMAGE = {"libc6", "libgcc-s1", "libstdc++6"}


def run(*cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def packages_of(paths):
    """path -> the package that ships it (merged /usr: either spelling), one dpkg -S call."""
    spellings = {}
    for path in paths:
        for p in (path, os.path.realpath(path)):
            spellings[p] = path
            spellings[p[4:] if p.startswith("/usr/") else "/usr" + p] = path
    r = subprocess.run(["dpkg", "-S"] + sorted(spellings), capture_output=True, text=True)
    out = {}
    for line in r.stdout.splitlines():  # "pkg[:arch][, pkg...]: /path"
        pkg, _, shipped = line.partition(": ")
        if shipped in spellings:
            out[spellings[shipped]] = pkg.split(",")[0].split(":")[0].strip()
    missing = sorted(set(paths) - set(out))
    if missing:
        raise SystemExit(f"runtime-packages: no package ships {', '.join(missing)}")
    return out


def needed(binaries):
    paths = set()
    for binary in binaries:
        names = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", run("readelf", "-d", binary))
        resolved = dict(re.findall(r"^\s*(\S+) => (/\S+)", run("ldd", binary), re.MULTILINE))
        for name in names:
            if name.startswith("ld-linux"):
                continue
            if name not in resolved:
                raise SystemExit(f"runtime-packages: ldd does not resolve {name} of {binary}")
            paths.add(resolved[name])
    return sorted(set(packages_of(paths).values()) - IN_EVERY_IMAGE)


def closure(cache, depcache, names):
    """name -> candidate version of every package `names` pull in, themselves included."""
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
            name = ver.parent_pkg.name
            if name in seen:
                continue
        if ver is None:
            raise SystemExit(f"runtime-packages: no installable version of {name}")
        seen[name] = ver
        for kind in ("PreDepends", "Depends"):
            for group in ver.depends_list.get(kind, []):
                for dep in group:  # the first alternative that has a version or a provider
                    target = dep.target_pkg
                    if depcache.get_candidate_ver(target) is not None or target.provides_list:
                        todo.append(target.name)
                        break
    return seen


def size(names, show_list):
    import apt_pkg  # python3-apt; only this mode needs it
    apt_pkg.init()
    cache = apt_pkg.Cache(progress=None)
    depcache = apt_pkg.DepCache(cache)
    pulled = closure(cache, depcache, names)
    required = [p.name for p in cache.packages if depcache.get_candidate_ver(p) is not None and
                depcache.get_candidate_ver(p).priority == apt_pkg.PRI_REQUIRED]
    base = set(closure(cache, depcache, required + ["apt"]))
    kib = {n: v.installed_size // 1024 for n, v in pulled.items()}  # bytes -> KiB
    extra = {n: s for n, s in kib.items() if n not in base}
    if show_list:
        for n, s in sorted(extra.items(), key=lambda x: -x[1]):
            print(f"{s:>9} KiB  {n}")
    print(f"{len(names)} packages -> {len(pulled)} with dependencies, "
          f"{sum(kib.values()) / 1024:.1f} MiB installed; beyond the base: {len(extra)} "
          f"packages, {sum(extra.values()) / 1024:.1f} MiB")


def main(argv):
    if not argv or argv[0] not in ("needed", "size"):
        raise SystemExit(__doc__)
    mode, args = argv[0], argv[1:]
    if mode == "needed":
        print("\n".join(needed(args)))
        return
    names = [a for a in args if not a.startswith("--")]
    if "--runtime" in args:
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "install-deps.sh")
        names += run("bash", script, "--print-runtime").split()
    if not names:
        raise SystemExit(__doc__)
    size(names, "--list" in args)


if __name__ == "__main__":
    main(sys.argv[1:])
