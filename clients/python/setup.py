"""Build step of the digmap client: copies the API's .proto files into the package and
generates the gRPC stubs next to them (protoc + grpc_python_plugin), at build time only.

The protos come from, in this order: $DIGMAP_PROTO_ROOT; ./proto (an sdist, or a copy of this
folder made self-contained); ../../proto (the digmap checkout). The generated modules live in
digmap_client.v1 (digmap/v1/*.proto) and digmap_client.grpc_health_v1 (grpc.health.v1); their
imports are rewritten from `digmap.v1` to `digmap_client.v1`, so the package claims no
top-level name but its own and nothing is written at import time.
"""
import glob
import os
import re
import shutil
import subprocess
import tempfile

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE = "digmap_client"
# health.proto is compiled from a copy under another path inside the package.
HEALTH_PROTO = "grpc/health/v1/health.proto"
HEALTH_COPY = "grpc_health_v1/health.proto"  # not grpc/..., which would shadow `grpc`


def proto_root():
    candidates = [os.environ.get("DIGMAP_PROTO_ROOT", ""), os.path.join(HERE, "proto"),
                  os.path.join(HERE, "..", "..", "proto")]
    for root in candidates:
        if root and os.path.isfile(os.path.join(root, "digmap", "v1", "common.proto")):
            return os.path.normpath(root)
    raise RuntimeError("digmap protos not found: tried " + ", ".join(c for c in candidates if c) +
                       " (set DIGMAP_PROTO_ROOT to the folder holding digmap/v1/*.proto)")


def api_protos(root):
    """The API's .proto files, relative to the proto root."""
    return sorted(glob.glob("digmap/v1/*.proto", root_dir=root)) + [HEALTH_PROTO]


def copy_protos(root, dest, rename=lambda rel: rel):
    for rel in api_protos(root):
        target = os.path.join(dest, rename(rel))
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(os.path.join(root, rel), target)


# `from digmap.v1 import x_pb2` / `from grpc_health_v1 import health_pb2` in generated code.
IMPORT_RE = re.compile(r"^from (digmap\.v1|grpc_health_v1) import ", re.MULTILINE)
MODULE_OF = {"digmap.v1": PACKAGE + ".v1", "grpc_health_v1": PACKAGE + ".grpc_health_v1"}


def generate(proto_dir, package_dir):
    """Runs protoc on the copies in proto_dir; writes package_dir/v1 and grpc_health_v1."""
    protos = [os.path.relpath(p, proto_dir)
              for p in glob.glob(os.path.join(proto_dir, "**", "*.proto"), recursive=True)]
    plugin = os.environ.get("DIGMAP_GRPC_PYTHON_PLUGIN", "/usr/bin/grpc_python_plugin")
    protoc = os.environ.get("DIGMAP_PROTOC", shutil.which("protoc") or "/usr/bin/protoc")
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([protoc, f"--proto_path={proto_dir}", f"--python_out={out}",
                        f"--grpc_out={out}", f"--plugin=protoc-gen-grpc={plugin}"] +
                       sorted(protos), check=True)
        for src_pkg, dest_pkg in (("digmap/v1", "v1"), ("grpc_health_v1", "grpc_health_v1")):
            dest = os.path.join(package_dir, dest_pkg)
            shutil.rmtree(dest, ignore_errors=True)
            os.makedirs(dest)
            with open(os.path.join(dest, "__init__.py"), "w") as f:
                f.write(f'"""Generated from {src_pkg}/*.proto at build time."""\n')
            for path in sorted(glob.glob(os.path.join(out, src_pkg, "*.py"))):
                with open(path) as f:
                    text = IMPORT_RE.sub(lambda m: f"from {MODULE_OF[m.group(1)]} import ",
                                         f.read())
                if re.search(r"^(from|import) (digmap|grpc_health_v1)\b", text, re.MULTILINE):
                    raise RuntimeError(f"{path}: an import was not rewritten")
                with open(os.path.join(dest, os.path.basename(path)), "w") as f:
                    f.write(text)


class BuildPyWithStubs(build_py):
    """build_py, then the protos copied into the package and their stubs generated."""

    def run(self):
        super().run()
        package_dir = os.path.join(self.build_lib, PACKAGE)
        proto_dir = os.path.join(package_dir, "proto")
        shutil.rmtree(proto_dir, ignore_errors=True)
        copy_protos(proto_root(), proto_dir,
                    lambda rel: HEALTH_COPY if rel == HEALTH_PROTO else rel)
        generate(proto_dir, package_dir)


class SdistWithProtos(sdist):
    """An sdist that builds anywhere: the protos travel in its proto/ folder."""

    def make_release_tree(self, base_dir, files):
        super().make_release_tree(base_dir, files)
        copy_protos(proto_root(), os.path.join(base_dir, "proto"))


setup(cmdclass={"build_py": BuildPyWithStubs, "sdist": SdistWithProtos})
