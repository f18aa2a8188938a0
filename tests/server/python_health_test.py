#!/usr/bin/python3
"""Starts the real digmapd and checks it with Debian's python3-grpcio: health + ServerInfo."""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

ARGS = None


def generate_stubs(proto_root, out_dir):
    """Python stubs from the repo's protos. health.proto is compiled from a copy under
    grpc_health_v1/ so its module does not shadow the installed `grpc` package."""
    protoc = ["protoc", f"--python_out={out_dir}", f"--grpc_out={out_dir}",
              "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin"]
    subprocess.run(protoc + [f"--proto_path={proto_root}", "digmap/v1/common.proto",
                             "digmap/v1/server.proto"], check=True)
    health_root = os.path.join(out_dir, "health_src")
    os.makedirs(os.path.join(health_root, "grpc_health_v1"))
    with open(os.path.join(proto_root, "grpc/health/v1/health.proto")) as src, \
            open(os.path.join(health_root, "grpc_health_v1/health.proto"), "w") as dst:
        dst.write(src.read())
    subprocess.run(protoc + [f"--proto_path={health_root}", "grpc_health_v1/health.proto"],
                   check=True)
    sys.path.insert(0, out_dir)


class DaemonHealthTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        generate_stubs(ARGS.proto_root, cls.tmp.name)
        port_file = os.path.join(cls.tmp.name, "port")
        cls.proc = subprocess.Popen([ARGS.digmapd, "--listen", "127.0.0.1:0", "--data-dir",
                                     os.path.join(cls.tmp.name, "data"), "--port-file", port_file,
                                     "--default-model-file", ARGS.default_model],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        deadline = time.time() + 20
        cls.port = 0
        while time.time() < deadline and cls.port == 0:
            if os.path.exists(port_file):
                with open(port_file) as f:
                    text = f.read().strip()
                cls.port = int(text) if text else 0
            if cls.proc.poll() is not None:
                raise RuntimeError(f"digmapd exited with {cls.proc.returncode}")
            time.sleep(0.05)
        if cls.port == 0:
            raise RuntimeError("digmapd did not write its port")

    @classmethod
    def tearDownClass(cls):
        if cls.proc.poll() is None:
            cls.proc.kill()
            cls.proc.wait()
        cls.tmp.cleanup()

    def channel(self):
        import grpc
        return grpc.insecure_channel(f"127.0.0.1:{self.port}")

    def test_health_is_serving(self):
        from grpc_health_v1 import health_pb2, health_pb2_grpc
        with self.channel() as ch:
            stub = health_pb2_grpc.HealthStub(ch)
            resp = stub.Check(health_pb2.HealthCheckRequest(service=""), timeout=5)
            self.assertEqual(resp.status, health_pb2.HealthCheckResponse.SERVING)

    def test_server_info(self):
        from digmap.v1 import server_pb2, server_pb2_grpc
        with self.channel() as ch:
            info = server_pb2_grpc.ServerInfoStub(ch).GetServerInfo(
                server_pb2.GetServerInfoRequest(), timeout=5)
            self.assertEqual(len(info.object_classes), 7)
            self.assertIn("personal_vehicle", info.object_classes)

    def test_zz_sigterm_exits_zero(self):
        self.proc.send_signal(signal.SIGTERM)
        self.assertEqual(self.proc.wait(timeout=20), 0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--digmapd", required=True)
    parser.add_argument("--proto-root", required=True)
    parser.add_argument("--default-model", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
