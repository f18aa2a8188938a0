#!/usr/bin/python3
"""The installed Python client (clients/python, pip-installed into a venv by
python_client_install_test) against the real digmapd: a simulated site written by digmap-sim,
uploads, detections, parking inside the true dump-truck area, a path, garbage, and a
relocalization session on the simulator's landmark map. Run with the venv's python."""
import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

ARGS = None


def point_in_polygon(x, y, poly):
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        xi, yi = poly[i]
        xj, yj = poly[j]
        if (yi > y) != (yj > y) and x < xi + (y - yi) * (xj - xi) / (yj - yi):
            inside = not inside
        j = i
    return inside


class PythonClientE2eTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        global digmap_client
        import digmap_client
        # The installed package, not the source tree.
        assert "site-packages" in digmap_client.__file__, digmap_client.__file__
        cls.sim_dir = os.path.join(cls.tmp.name, "sim")
        subprocess.run([ARGS.digmap_sim, "--out", cls.sim_dir, "--preset", "default", "--days", "2",
                        "--ortho"], check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(cls.sim_dir, "site.json")) as f:
            cls.site_json = json.load(f)
        port_file = os.path.join(cls.tmp.name, "port")
        cls.proc = subprocess.Popen([ARGS.digmapd, "--listen", "127.0.0.1:0", "--data-dir",
                                     os.path.join(cls.tmp.name, "data"), "--port-file", port_file,
                                     "--default-model-file", ARGS.default_model],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        port = 0
        while time.time() < deadline and not port:
            if os.path.exists(port_file):
                with open(port_file) as f:
                    text = f.read().strip()
                port = int(text) if text else 0
            if cls.proc.poll() is not None:
                raise RuntimeError(f"digmapd exited with {cls.proc.returncode}")
            time.sleep(0.05)
        cls.client = digmap_client.Client(f"127.0.0.1:{port}")
        g = cls.site_json["grid"]
        e = cls.site_json["entrance"]
        cls.site = cls.client.create_site(
            "py", origin=(g["origin_x"], g["origin_y"]),
            size_m=(g["cols"] * g["cell_size"], g["rows"] * g["cell_size"]),
            cell_size=g["cell_size"], crs=g["crs"], entrance=(e["x"], e["y"], e["yaw"]))
        cls.flights = []
        for day, date in enumerate(cls.site_json["dates"]):
            resp = cls.client.upload(
                cls.site.id, os.path.join(cls.sim_dir, f"day_{day:02d}.tif"), date,
                ortho_path=os.path.join(cls.sim_dir, f"day_{day:02d}_ortho.tif"))
            cls.flights.append(resp.flight)

    @classmethod
    def tearDownClass(cls):
        cls.client.channel.close()
        if cls.proc.poll() is None:
            cls.proc.send_signal(signal.SIGTERM)
            cls.proc.wait(timeout=30)
        cls.tmp.cleanup()

    def test_uploads_produced_detections(self):
        self.assertEqual(len(self.flights), 2)
        dets = self.client.list_detections(self.flights[0].id)
        self.assertGreater(len(dets), 20)
        classes = {digmap_client.class_name(d.object_class) for d in dets}
        self.assertIn("dump_truck", classes)

    def test_area_label_and_what_to_label_next(self):
        import grpc
        flight = self.flights[0].id
        dets = self.client.list_detections(flight)
        d = dets[0]
        side = max(d.box.length, d.box.width) + 1.0
        label = self.client.label_area(flight, "dump_truck",
                                       box=(d.box.center.x, d.box.center.y, side, side, 0.0))
        self.assertGreater(label.id, 0)
        self.assertGreater(label.num_cells, 0)
        self.assertEqual(len(label.area.vertices), 4)
        x, y = d.box.center.x, d.box.center.y
        with self.assertRaises(grpc.RpcError) as ctx:  # a bow tie
            self.client.label_area(flight, "dump_truck",
                                   polygon=[(x, y), (x + 2, y + 2), (x + 2, y), (x, y + 2)])
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        with self.assertRaises(ValueError):
            self.client.label_area(flight, "dump_truck")
        ranked = self.client.label_next(flight_id=flight, limit=5)
        self.assertEqual(ranked.unlabelled, len(dets))
        self.assertEqual(len(ranked.candidates), min(5, len(dets)))
        margins = [c.margin for c in ranked.candidates]
        self.assertEqual(margins, sorted(margins))
        self.assertAlmostEqual(ranked.expected_gain,
                               sum(c.expected_gain for c in ranked.candidates))
        site = self.client.label_next(site_id=self.site.id, limit=1000)
        self.assertGreaterEqual(site.unlabelled, len(dets))
        with self.assertRaises(grpc.RpcError) as ctx:  # multi-site training: an unknown site
            self.client.train_classifier(self.site.id, other_site_ids=[self.site.id + 999])
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.NOT_FOUND)

    def test_repeated_upload_is_idempotent(self):
        resp = self.client.upload(self.site.id, os.path.join(self.sim_dir, "day_00.tif"),
                                  self.site_json["dates"][0],
                                  ortho_path=os.path.join(self.sim_dir, "day_00_ortho.tif"))
        self.assertTrue(resp.duplicate)
        self.assertEqual(resp.flight.id, self.flights[0].id)

    def test_parking_is_inside_the_true_dump_truck_area(self):
        resp = self.client.suggest_parking(self.site.id, "dump_truck", k=3, with_path=True)
        self.assertTrue(resp.suggestions, resp.reason)
        areas = [a["polygon"] for a in self.site_json["areas"] if a["class"] == "dump_truck"]
        for s in resp.suggestions:
            self.assertTrue(any(point_in_polygon(s.pose.x, s.pose.y, a) for a in areas),
                            f"({s.pose.x}, {s.pose.y})")
        self.assertGreater(len(resp.path.points), 1)
        best = resp.suggestions[0].pose
        path = self.client.plan_path(self.site.id, (best.x, best.y))
        self.assertLessEqual(path.path.occupied_share, path.obstacle_only.occupied_share)
        # The orthophotos' roads are known to the planner (without them the share is 0).
        self.assertGreater(path.path.road_share, 0.0)
        self.assertLessEqual(path.path.road_share, 1.0)

    def test_exports_write_georeferenced_files(self):
        import grpc
        from digmap_client import export_pb2
        out = os.path.join(self.tmp.name, "exports")
        os.makedirs(out, exist_ok=True)
        dem = self.client.export_raster(self.site.id, "dem", out, cog=True)
        self.assertEqual(dem, os.path.join(out, f"site{self.site.id}_dem.tif"))
        with open(dem, "rb") as f:
            self.assertIn(f.read(4), (b"II*\x00", b"MM\x00*"))  # a TIFF
        field = self.client.export_raster(self.site.id, "field", out, object_class="dump_truck")
        self.assertTrue(field.endswith("_field_dump_truck.tif"))
        req = export_pb2.ExportRequest(site_id=self.site.id)
        req.nav2.layer = export_pb2.NAV2_LAYER_KEEPOUT
        files = self.client.export(req, out)
        self.assertEqual(len(files), 3)
        with open(files[f"site{self.site.id}_keepout_mask.yaml"]) as f:
            self.assertIn("mode: trinary", f.read())
        self.assertFalse([n for n in os.listdir(out) if n.endswith(".part")])
        req = export_pb2.ExportRequest(site_id=self.site.id, name="../escape")
        req.raster.layer = export_pb2.RASTER_LAYER_DEM
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.export(req, out)
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)

    def test_model_exported_and_imported_on_another_site(self):
        import grpc
        from digmap_client import detection_pb2
        g = self.site_json["grid"]
        other = self.client.create_site(
            "py-models", origin=(g["origin_x"], g["origin_y"]),
            size_m=(g["cols"] * g["cell_size"], g["rows"] * g["cell_size"]),
            cell_size=g["cell_size"], crs=g["crs"])
        self.client.upload(other.id, os.path.join(self.sim_dir, "day_01.tif"),
                           self.site_json["dates"][1])
        active = self.client.detections.GetModelInfo(
            detection_pb2.GetModelInfoRequest(site_id=self.site.id))
        exported = self.client.export_model(active.model_id)
        self.assertEqual(exported.info.model_id, active.model_id)
        imported = self.client.import_model(other.id, exported.model, "from py")
        self.assertEqual(imported.site_id, other.id)
        job = self.client.wait_reclassified(other.id, timeout_s=120)
        self.assertEqual(job.state, detection_pb2.RECLASSIFICATION_STATE_DONE, job.error)
        self.assertEqual((job.flights_done, job.flights_total), (1, 1))
        versions = self.client.list_models(other.id)
        self.assertEqual(versions.active_model_id, imported.model_id)
        self.assertIn(active.model_id, [m.model_id for m in versions.models])
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.import_model(other.id, b"\x00garbage" * 100)
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)

    def test_garbage_upload_is_invalid_argument(self):
        import grpc
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.upload_bytes(self.site.id, b"\x00garbage" * 100, "2026-06-01")
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.plan_path(self.site.id, (0.0, 0.0))
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.OUT_OF_RANGE)

    def import_landmarks_and_read_the_drive(self):
        """Imports the simulator's landmark map; returns the drive's (left, right, odom) steps
        and true positions."""
        lms = self.site_json["landmarks"]
        lines = []
        for a in lms:
            ds = [math.hypot(a["x"] - b["x"], a["y"] - b["y"]) for b in lms]
            lines.append(f'{a["category"]}, {a["x"]!r}, {a["y"]!r}: ' + ", ".join(f"{d:.3f}" for d in ds))
        imported = self.client.import_sparse_map(self.site.id, "\n".join(lines) + "\n")
        self.assertGreater(len(imported.nodes), 3)
        with open(os.path.join(self.sim_dir, "drive.csv")) as f:
            rows = list(csv.DictReader(f))
        steps, truth = [], []
        for i, r in enumerate(rows):
            left = (r["left_category"], float(r["left_distance"])) if r["left_category"] else None
            right = (r["right_category"], float(r["right_distance"])) if r["right_category"] else None
            odom = (0.0, 0.0, 0.0) if i == 0 else (float(r["odom_forward"]), float(r["odom_left"]),
                                                    float(r["odom_yaw"]))
            steps.append((left, right, odom))
            truth.append((float(r["x"]), float(r["y"])))
        return steps, truth

    def assert_converges_near_the_truth(self, responses, truth):
        for resp, (x, y) in zip(responses, truth):
            if resp.converged:
                self.assertLess(math.hypot(resp.best.pose.x - x, resp.best.pose.y - y), 2.0)
                return resp.step
        self.fail("relocalization did not converge on the drive")

    def test_relocalization_on_the_landmark_map(self):
        steps, truth = self.import_landmarks_and_read_the_drive()
        session = self.client.start_relocalization(self.site.id)
        responses = (self.client.observe(session, *step) for step in steps)
        self.assert_converges_near_the_truth(responses, truth)

    def test_relocalization_over_one_stream(self):
        steps, truth = self.import_landmarks_and_read_the_drive()
        session = self.client.start_relocalization(self.site.id)
        stream = self.client.observe_stream(session, steps)
        step = self.assert_converges_near_the_truth(stream, truth)
        stream.cancel()
        self.assertGreater(step, 1)

    def test_surface_labels_train_the_site_surface_model(self):
        # Runs after the planning tests (alphabetical order): the site model it trains knows
        # roads only, and re-classifies the latest flight with it.
        import grpc
        g = self.site_json["grid"]
        cs = g["cell_size"]
        road = self.site_json["roads"][0]
        (x0, y), (x1, _) = road[0], road[1]
        # A rectangle inside the first road, its edges on cell edges: known cell count.
        snap = lambda v, o: o + round((v - o) / cs) * cs  # noqa: E731
        left, right = snap(min(x0, x1) + 5.0, g["origin_x"]), snap(min(x0, x1) + 45.0, g["origin_x"])
        low, high = snap(y - 1.0, g["origin_y"]), snap(y + 1.0, g["origin_y"])
        rect = [(left, low), (right, low), (right, high), (left, high)]
        expected = round((right - left) / cs) * round((high - low) / cs)
        for flight in self.flights:
            resp = self.client.label_surface(flight.id, regions=[("road", rect)])
            self.assertEqual(resp.labelled_cells, expected)
            self.assertEqual(resp.cells_per_class[1], expected)
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.label_surface(self.flights[0].id, regions=[("lava", rect)])
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertFalse(self.client.surface_model_info(self.site.id).site_model)
        info = self.client.train_surface_classifier(self.site.id)
        self.assertTrue(info.site_model)
        self.assertEqual(info.labelled_flights, 2)
        self.assertEqual(info.trained_cells, 2 * expected)
        self.assertGreater(info.held_out_accuracy, 0.9)
        self.assertEqual(info.reclassified_flight_id, self.flights[-1].id)
        self.assertTrue(self.client.surface_model_info(self.site.id).site_model)


def start_digmapd(tmp, *extra):
    """digmapd on a fresh port in tmp; returns (process, port)."""
    port_file = os.path.join(tmp, "port")
    proc = subprocess.Popen([ARGS.digmapd, "--listen", "127.0.0.1:0", "--data-dir",
                             os.path.join(tmp, "data"), "--port-file", port_file,
                             "--default-model-file", ARGS.default_model, *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    deadline = time.time() + 30
    while time.time() < deadline:
        if os.path.exists(port_file):
            with open(port_file) as f:
                text = f.read().strip()
            if text:
                return proc, int(text)
        if proc.poll() is not None:
            raise RuntimeError(f"digmapd exited with {proc.returncode}")
        time.sleep(0.05)
    raise RuntimeError("digmapd did not start")


class PythonClientAuthTest(unittest.TestCase):
    """Token (argument and DIGMAP_TOKEN) and TLS with a CA, against a daemon with auth on."""

    @classmethod
    def setUpClass(cls):
        global digmap_client
        import digmap_client
        import grpc
        cls.grpc = grpc
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        made = subprocess.run([ARGS.digmapd, "token", "create", "--role", "admin", "--data-dir",
                               os.path.join(d, "data")], check=True, capture_output=True,
                              text=True)
        cls.token = made.stdout.strip()
        subprocess.run(
            "openssl req -x509 -newkey rsa:2048 -nodes -keyout key.pem -out cert.pem -days 2 "
            "-subj /CN=localhost -addext subjectAltName=DNS:localhost,IP:127.0.0.1",
            shell=True, check=True, cwd=d, capture_output=True)
        cls.ca = os.path.join(d, "cert.pem")
        cls.proc, cls.port = start_digmapd(d, "--tls-cert", cls.ca, "--tls-key",
                                           os.path.join(d, "key.pem"))

    @classmethod
    def tearDownClass(cls):
        cls.proc.send_signal(signal.SIGTERM)
        cls.proc.wait(timeout=30)
        cls.tmp.cleanup()

    def test_token_and_ca(self):
        with digmap_client.Client(f"127.0.0.1:{self.port}", timeout=10, token=self.token,
                                  ca=self.ca) as c:
            self.assertTrue(c.serving())
            site = c.create_site("tls", origin=(381000, 3951000), size_m=(20, 20))
            self.assertGreater(site.id, 0)

    def test_token_from_the_environment(self):
        os.environ["DIGMAP_TOKEN"] = self.token
        try:
            with digmap_client.Client(f"127.0.0.1:{self.port}", timeout=10, ca=self.ca) as c:
                c.sites.ListSites(digmap_client.site_pb2.ListSitesRequest(), timeout=10)
        finally:
            del os.environ["DIGMAP_TOKEN"]

    def test_no_or_bad_token_is_unauthenticated(self):
        for token in ("", "dgm_" + "0" * 64):
            with digmap_client.Client(f"127.0.0.1:{self.port}", timeout=10, token=token,
                                      ca=self.ca) as c:
                with self.assertRaises(self.grpc.RpcError) as e:
                    c.sites.ListSites(digmap_client.site_pb2.ListSitesRequest(), timeout=10)
                self.assertEqual(e.exception.code(), self.grpc.StatusCode.UNAUTHENTICATED)
                self.assertNotIn(self.token, e.exception.details())

    def test_plaintext_is_refused_by_the_tls_port(self):
        with digmap_client.Client(f"127.0.0.1:{self.port}", timeout=5, token=self.token) as c:
            with self.assertRaises(self.grpc.RpcError) as e:
                c.sites.ListSites(digmap_client.site_pb2.ListSitesRequest(), timeout=5)
            self.assertEqual(e.exception.code(), self.grpc.StatusCode.UNAVAILABLE)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--digmapd", required=True)
    parser.add_argument("--digmap-sim", required=True)
    parser.add_argument("--default-model", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
