"""Generates the Python stubs of digmap's protos (python3 -m digmap_client.generate)."""
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
GEN = os.environ.get("DIGMAP_CLIENT_GEN_DIR", os.path.join(HERE, "_gen"))
PROTO_ROOT = os.environ.get("DIGMAP_PROTO_ROOT",
                            os.path.normpath(os.path.join(HERE, "..", "..", "..", "proto")))
PROTOS = ["common", "server", "site", "flight", "detection", "semantic_map", "query", "reloc",
          "surface"]


def ensure_generated(force=False):
    """Returns the folder holding the generated modules, generating them when missing or
    older than the protos."""
    stamp = os.path.join(GEN, ".stamp")
    sources = [os.path.join(PROTO_ROOT, "digmap", "v1", p + ".proto") for p in PROTOS]
    if not force and os.path.exists(stamp) and all(
            os.path.getmtime(s) <= os.path.getmtime(stamp) for s in sources if os.path.exists(s)):
        return GEN
    if not all(os.path.exists(s) for s in sources):
        raise RuntimeError(f"digmap protos not found under {PROTO_ROOT} (set DIGMAP_PROTO_ROOT)")
    shutil.rmtree(GEN, ignore_errors=True)
    os.makedirs(GEN)
    protoc = ["protoc", f"--python_out={GEN}", f"--grpc_out={GEN}",
              "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin"]
    subprocess.run(protoc + [f"--proto_path={PROTO_ROOT}"] +
                   [f"digmap/v1/{p}.proto" for p in PROTOS], check=True)
    # health.proto under another package path, so it does not shadow the `grpc` package.
    health_src = os.path.join(GEN, "_health_src", "grpc_health_v1")
    os.makedirs(health_src)
    shutil.copy(os.path.join(PROTO_ROOT, "grpc", "health", "v1", "health.proto"), health_src)
    subprocess.run(protoc + [f"--proto_path={os.path.dirname(health_src)}",
                             "grpc_health_v1/health.proto"], check=True)
    for pkg in ("digmap", "digmap/v1", "grpc_health_v1"):
        open(os.path.join(GEN, pkg, "__init__.py"), "a").close()
    open(stamp, "w").close()
    return GEN


if __name__ == "__main__":
    print(ensure_generated(force="--force" in sys.argv))
