"""Python client for digmapd (the digmap construction-site map server).

Install it (the gRPC stubs are generated from the protos at build time, into the package):

    python3 -m venv --system-site-packages venv   # Debian: /usr/bin/python3
    venv/bin/pip install --no-build-isolation --no-index ./clients/python

    from digmap_client import Client
    with Client("127.0.0.1:50051") as c:
        site = c.create_site("demo", origin=(381000, 3951000), size_m=(200, 150))
        flight = c.upload(site.id, "day_00.tif", "2026-04-01")
        print(c.suggest_parking(site.id, "dump_truck"))

The message and stub modules are digmap_client.v1.<name>_pb2 / _pb2_grpc (also exported as
digmap_client.<name>_pb2) and digmap_client.grpc_health_v1.health_pb2.
"""
try:
    from digmap_client.v1 import (common_pb2, detection_pb2, detection_pb2_grpc, export_pb2,
                                  export_pb2_grpc, flight_pb2, flight_pb2_grpc, query_pb2, query_pb2_grpc, reloc_pb2,
                                  reloc_pb2_grpc, semantic_map_pb2, semantic_map_pb2_grpc,
                                  server_pb2, server_pb2_grpc, site_pb2, site_pb2_grpc,
                                  surface_pb2, surface_pb2_grpc)
    from digmap_client.grpc_health_v1 import health_pb2, health_pb2_grpc
except ModuleNotFoundError as e:
    if not (e.name or "").startswith(("digmap_client.v1", "digmap_client.grpc_health_v1")):
        raise
    raise ImportError(  # the source tree, never built
        "digmap_client has no generated stubs: this is the source tree. Install the package "
        "(pip install --no-build-isolation --no-index ./clients/python into a venv made with "
        "--system-site-packages) and import it from there") from e

import collections  # noqa: E402
import os  # noqa: E402

import grpc  # noqa: E402

__all__ = ["Client", "object_class", "class_name", "common_pb2", "detection_pb2",
           "export_pb2", "flight_pb2", "query_pb2", "reloc_pb2", "semantic_map_pb2", "server_pb2", "site_pb2",
           "surface_pb2", "health_pb2"]
__version__ = "0.1.0"

CHUNK = 1 << 20


def object_class(name):
    """'dump_truck' -> common_pb2.OBJECT_CLASS_DUMP_TRUCK."""
    return common_pb2.ObjectClass.Value("OBJECT_CLASS_" + name.upper())


def class_name(value):
    """common_pb2.OBJECT_CLASS_DUMP_TRUCK -> 'dump_truck'."""
    return common_pb2.ObjectClass.Name(value)[len("OBJECT_CLASS_"):].lower()


class _CallDetails(collections.namedtuple(
        "_CallDetails", ("method", "timeout", "metadata", "credentials", "wait_for_ready",
                         "compression")), grpc.ClientCallDetails):
    pass


class _Bearer(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor,
              grpc.StreamUnaryClientInterceptor, grpc.StreamStreamClientInterceptor):
    """Adds 'authorization: Bearer <token>' to every call. Metadata rather than call
    credentials: gRPC sends those over TLS only, and digmapd checks tokens on loopback
    plaintext too."""

    def __init__(self, token):
        self._header = ("authorization", "Bearer " + token)

    def _with_token(self, d):
        return _CallDetails(d.method, d.timeout, list(d.metadata or []) + [self._header],
                            d.credentials, d.wait_for_ready, d.compression)

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._with_token(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._with_token(details), request)

    def intercept_stream_unary(self, continuation, details, requests):
        return continuation(self._with_token(details), requests)

    def intercept_stream_stream(self, continuation, details, requests):
        return continuation(self._with_token(details), requests)


def _read(path):
    with open(path, "rb") as f:
        return f.read()


class Client:
    """Thin wrapper over the digmap.v1 stubs. Every method raises grpc.RpcError on failure;
    its .code() is the precise status (INVALID_ARGUMENT, NOT_FOUND, ...; UNAUTHENTICATED
    without a valid token, PERMISSION_DENIED outside the token's role or sites).

    token: digmapd's API token (default: $DIGMAP_TOKEN; none: no authorization sent).
    ca: a PEM file of the CA that signed the server's certificate: connect with TLS.
    client_cert, client_key: PEM files for mTLS (with ca)."""

    def __init__(self, address="127.0.0.1:50051", timeout=600.0, token=None, ca=None,
                 client_cert=None, client_key=None):
        options = [("grpc.max_receive_message_length", 256 << 20)]
        if (client_cert is None) != (client_key is None):
            raise ValueError("client_cert and client_key go together")
        if ca is not None:
            creds = grpc.ssl_channel_credentials(
                root_certificates=_read(ca),
                private_key=_read(client_key) if client_key else None,
                certificate_chain=_read(client_cert) if client_cert else None)
            self._raw_channel = grpc.secure_channel(address, creds, options=options)
        elif client_cert is not None:
            raise ValueError("client_cert and client_key need ca (TLS)")
        else:
            self._raw_channel = grpc.insecure_channel(address, options=options)
        token = token if token is not None else os.environ.get("DIGMAP_TOKEN", "")
        self.channel = (grpc.intercept_channel(self._raw_channel, _Bearer(token)) if token
                        else self._raw_channel)
        self.timeout = timeout
        self.health = health_pb2_grpc.HealthStub(self.channel)
        self.info = server_pb2_grpc.ServerInfoStub(self.channel)
        self.sites = site_pb2_grpc.SiteServiceStub(self.channel)
        self.flights = flight_pb2_grpc.FlightServiceStub(self.channel)
        self.detections = detection_pb2_grpc.DetectionServiceStub(self.channel)
        self.semantic = semantic_map_pb2_grpc.SemanticMapServiceStub(self.channel)
        self.queries = query_pb2_grpc.QueryServiceStub(self.channel)
        self.reloc = reloc_pb2_grpc.RelocalizationServiceStub(self.channel)
        self.surface = surface_pb2_grpc.SurfaceServiceStub(self.channel)
        self.exports = export_pb2_grpc.ExportServiceStub(self.channel)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._raw_channel.close()

    def serving(self):
        resp = self.health.Check(health_pb2.HealthCheckRequest(service=""), timeout=self.timeout)
        return resp.status == health_pb2.HealthCheckResponse.SERVING

    def create_site(self, name, origin, size_m, cell_size=0.25, crs="EPSG:6691", entrance=None):
        grid = common_pb2.SiteGrid(crs=crs, origin_x=origin[0], origin_y=origin[1],
                                   cell_size=cell_size, rows=round(size_m[1] / cell_size),
                                   cols=round(size_m[0] / cell_size))
        req = site_pb2.CreateSiteRequest(name=name, grid=grid)
        if entrance is not None:
            req.entrance.CopyFrom(common_pb2.Pose2D(x=entrance[0], y=entrance[1],
                                                    yaw=entrance[2] if len(entrance) > 2 else 0))
        return self.sites.CreateSite(req, timeout=self.timeout)

    def upload(self, site_id, path, capture_time, fmt=flight_pb2.FLIGHT_FORMAT_GEOTIFF,
               ortho_path=None):
        """Streams a file (and optionally an RGB orthophoto GeoTIFF) in 1 MiB chunks; returns
        the UploadFlightResponse."""
        with open(path, "rb") as f:
            data = f.read()
        ortho = b""
        if ortho_path:
            with open(ortho_path, "rb") as f:
                ortho = f.read()
        return self.upload_bytes(site_id, data, capture_time, fmt, ortho)

    def upload_bytes(self, site_id, data, capture_time, fmt=flight_pb2.FLIGHT_FORMAT_GEOTIFF,
                     ortho=b""):
        def messages():
            yield flight_pb2.UploadFlightRequest(header=flight_pb2.UploadHeader(
                site_id=site_id, capture_time=capture_time, format=fmt, total_bytes=len(data),
                ortho_bytes=len(ortho)))
            for off in range(0, len(data), CHUNK):
                yield flight_pb2.UploadFlightRequest(chunk=data[off:off + CHUNK])
            for off in range(0, len(ortho), CHUNK):
                yield flight_pb2.UploadFlightRequest(ortho_chunk=ortho[off:off + CHUNK])
        return self.flights.UploadFlight(messages(), timeout=self.timeout)

    def list_detections(self, flight_id, classes=()):
        req = detection_pb2.ListDetectionsRequest(
            flight_id=flight_id, classes=[object_class(c) for c in classes])
        return self.detections.ListDetections(req, timeout=self.timeout).detections

    def label_area(self, flight_id, object_class_name, polygon=None, box=None):
        """Labels an area of a flight as one object of a class (an object the detector
        missed, merged or split): polygon [(x, y), ...] in world coordinates (3 to 256
        vertices), or box (cx, cy, length, width, yaw). Returns the AreaLabel: its id, the
        object's num_cells, the replaced_detection_ids it replaces in training."""
        if (polygon is None) == (box is None):
            raise ValueError("give either polygon or box")
        req = detection_pb2.LabelAreaRequest(flight_id=flight_id,
                                             object_class=object_class(object_class_name))
        if polygon is not None:
            for x, y in polygon:
                req.area.vertices.add(x=x, y=y)
        else:
            cx, cy, length, width, yaw = box
            req.box.CopyFrom(common_pb2.OrientedBox(center=common_pb2.WorldPoint(x=cx, y=cy),
                                                    length=length, width=width, yaw=yaw))
        return self.detections.LabelArea(req, timeout=self.timeout)

    def train_classifier(self, site_id, flight_ids=(), other_site_ids=()):
        """Trains the site's classifier on its labelled flights (all, or flight_ids) and, with
        other_site_ids, every labelled flight of those sites too; makes it active. Returns the
        ModelInfo with the training report (evaluation, held_out_flights, confusion,
        warnings)."""
        return self.detections.TrainClassifier(detection_pb2.TrainClassifierRequest(
            site_id=site_id, flight_ids=list(flight_ids), other_site_ids=list(other_site_ids)),
            timeout=self.timeout)

    def label_next(self, flight_id=0, site_id=0, limit=20):
        """What to label next: RankForLabellingResponse with the unlabelled detections of a
        flight (or, with site_id, of every flight of the site), most uncertain first (margin
        between the two most voted classes, then vote entropy), each with its expected_gain."""
        return self.detections.RankForLabelling(detection_pb2.RankForLabellingRequest(
            flight_id=flight_id, site_id=site_id, limit=limit), timeout=self.timeout)

    def suggest_parking(self, site_id, vehicle="dump_truck", k=3, with_path=False):
        return self.queries.SuggestParking(query_pb2.SuggestParkingRequest(
            site_id=site_id, vehicle=vehicle, k=k, with_path=with_path), timeout=self.timeout)

    def plan_path(self, site_id, goal, start=None, vehicle="dump_truck", compare=True):
        req = query_pb2.PlanPathRequest(site_id=site_id, vehicle=vehicle,
                                        goal=common_pb2.Pose2D(x=goal[0], y=goal[1]),
                                        compare_obstacle_only=compare)
        if start is not None:
            req.start.CopyFrom(common_pb2.Pose2D(x=start[0], y=start[1]))
        return self.queries.PlanPath(req, timeout=self.timeout)

    def render(self, site_id, path, with_detections=True):
        resp = self.semantic.RenderMap(semantic_map_pb2.RenderMapRequest(
            site_id=site_id, with_detections=with_detections), timeout=self.timeout)
        with open(path, "wb") as f:
            f.write(resp.png)
        return resp.width, resp.height

    def export(self, request, out_dir="."):
        """Runs ExportService.Export (an export_pb2.ExportRequest) and writes the streamed
        files into out_dir; returns {file name: path}. A name that is not a plain file name
        raises ValueError, so nothing is written outside out_dir."""
        import os
        written, current = {}, None
        try:
            for chunk in self.exports.Export(request, timeout=self.timeout):
                if chunk.file_name:
                    name = chunk.file_name
                    if name.startswith(".") or "/" in name or "\\" in name:
                        raise ValueError("the server sent an unsafe file name: %r" % name)
                    if current:
                        current.close()
                    written[name] = os.path.join(out_dir, name)
                    current = open(written[name] + ".part", "wb")
                if current is None:
                    raise ValueError("the server sent data before a file name")
                current.write(chunk.data)
            if current:
                current.close()
                current = None
            for path in written.values():
                os.replace(path + ".part", path)
            return written
        finally:
            if current:
                current.close()
            for path in written.values():
                if os.path.exists(path + ".part"):
                    os.remove(path + ".part")

    def export_raster(self, site_id, layer, out_dir=".", cog=False, object_class=None,
                      vehicle=""):
        """layer: 'dem', 'ground', 'height_above_ground', 'field', 'costmap' or
        'surface_classes'; returns the written path."""
        req = export_pb2.ExportRequest(site_id=site_id)
        req.raster.layer = export_pb2.RasterLayer.Value("RASTER_LAYER_" + layer.upper())
        req.raster.cog = cog
        req.raster.vehicle = vehicle
        if object_class:
            req.raster.object_class = globals()["object_class"](object_class)
        return next(iter(self.export(req, out_dir).values()))

    def import_sparse_map(self, site_id, text):
        return self.reloc.ImportSparseMap(reloc_pb2.ImportSparseMapRequest(
            site_id=site_id, map_file=text), timeout=self.timeout)

    def start_relocalization(self, site_id):
        return self.reloc.StartRelocalization(reloc_pb2.StartRelocalizationRequest(
            site_id=site_id), timeout=self.timeout).session_id

    @staticmethod
    def observe_request(session_id, left=None, right=None, odom=(0.0, 0.0, 0.0)):
        """An ObserveRequest; left/right: (category, distance_m) or None; odom: (forward_m,
        left_m, yaw_rad) since the previous step."""
        req = reloc_pb2.ObserveRequest(session_id=session_id, odom_forward_m=odom[0],
                                       odom_left_m=odom[1], odom_yaw_rad=odom[2])
        if left:
            req.left.CopyFrom(reloc_pb2.SideObservation(category=left[0], distance_m=left[1]))
        if right:
            req.right.CopyFrom(reloc_pb2.SideObservation(category=right[0], distance_m=right[1]))
        return req

    def observe(self, session_id, left=None, right=None, odom=(0.0, 0.0, 0.0)):
        """One relocalization step (see observe_request)."""
        return self.reloc.Observe(self.observe_request(session_id, left, right, odom),
                                  timeout=self.timeout)

    def observe_stream(self, session_id, steps):
        """Relocalization steps over one ObserveStream call: `steps` yields (left, right,
        odom) as observe() takes them; returns an iterator of ObserveResponse, one per step
        (stop reading, or call .cancel() on it, to end early)."""
        requests = (self.observe_request(session_id, *step) for step in steps)
        return self.reloc.ObserveStream(requests, timeout=self.timeout)

    def label_surface(self, flight_id, regions=(), raster=b""):
        """regions: (surface class name, [(x, y), ...]) pairs in world coordinates; raster:
        one byte per site cell (class index, 255 unlabelled). Replaces the flight's labels."""
        req = surface_pb2.LabelSurfaceRequest(flight_id=flight_id, raster=raster)
        for name, vertices in regions:
            r = req.regions.add(surface_class=name)
            for x, y in vertices:
                r.polygon.vertices.add(x=x, y=y)
        return self.surface.LabelSurface(req, timeout=self.timeout)

    def train_surface_classifier(self, site_id):
        return self.surface.TrainSurfaceClassifier(
            surface_pb2.TrainSurfaceClassifierRequest(site_id=site_id), timeout=self.timeout)

    def surface_model_info(self, site_id):
        return self.surface.GetSurfaceModelInfo(
            surface_pb2.GetSurfaceModelInfoRequest(site_id=site_id), timeout=self.timeout)

    # --- Model versions and the re-classification they start (docs/models.md) ---

    def list_models(self, site_id):
        """ListModelsResponse: the site's models and the default ones (.active marks the one
        in use), each with the evaluation its training measured."""
        return self.detections.ListModels(
            detection_pb2.ListModelsRequest(site_id=site_id), timeout=self.timeout)

    def activate_model(self, site_id, model_id):
        """Makes a model version the site's (activate, roll back); the stored flights are
        re-classified with it in the background (wait_reclassified)."""
        return self.detections.ActivateModel(
            detection_pb2.ActivateModelRequest(site_id=site_id, model_id=model_id),
            timeout=self.timeout)

    def export_model(self, model_id):
        """ExportedModel: .info (ModelInfo) and .model (the model file's bytes)."""
        return self.detections.ExportModel(
            detection_pb2.ExportModelRequest(model_id=model_id), timeout=self.timeout)

    def import_model(self, site_id, data, description=""):
        """Makes model file bytes (export_model(...).model) the site's active model;
        INVALID_ARGUMENT for bytes that are no usable model."""
        return self.detections.ImportModel(
            detection_pb2.ImportModelRequest(site_id=site_id, model=data,
                                             description=description),
            timeout=self.timeout)

    def reclassification(self, site_id):
        return self.detections.GetReclassification(
            detection_pb2.GetReclassificationRequest(site_id=site_id), timeout=self.timeout)

    def wait_reclassified(self, site_id, poll_s=0.2, timeout_s=None):
        """Polls until the site's re-classification is neither queued nor running; returns
        it (state DONE or FAILED). TimeoutError after timeout_s (default: self.timeout)."""
        import time
        busy = (detection_pb2.RECLASSIFICATION_STATE_QUEUED,
                detection_pb2.RECLASSIFICATION_STATE_RUNNING)
        deadline = time.monotonic() + (self.timeout if timeout_s is None else timeout_s)
        while True:
            job = self.reclassification(site_id)
            if job.state not in busy:
                return job
            if time.monotonic() > deadline:
                raise TimeoutError(f"site {site_id} is still being re-classified")
            time.sleep(poll_s)
