"""A run's log in MCAP for Foxglove, and the same channels served live.

Channels (Foxglove's well-known schemas where one fits; metres in the log,
REP-103/105 frames ``world`` → ``odom`` → ``base`` → ``camera``):

=======================  ==============================  ============================================
topic                    schema                          what
=======================  ==============================  ============================================
/camera/image            foxglove.CompressedImage        every (n-th) frame, PNG (lossless, for replay)
/camera/calibration      foxglove.CameraCalibration      the calibrated camera, with each logged frame
/camera/annotations      foxglove.ImageAnnotations       stripe points, seam lines, crossings, case
/tf                      foxglove.FrameTransforms        world→odom, odom→base, base→camera
/seam/map                foxglove.SceneUpdate            the seam as mapped: crossings in odom
/seam/measurement        seamtrack.SeamMeasurement       θ, l, gap, flush per image (JSON, plottable)
/seam/raw                seamtrack.Measurement           the vision's full result, with each frame (JSON)
/robot/command           seamtrack.Command               the decision taken (JSON)
/world/seam              foxglove.SceneUpdate            simulation: the true seam, once
/seam/truth              seamtrack.SeamTruth             simulation: true θ, l and errors (JSON)
=======================  ==============================  ============================================

In simulation world→odom is the true pose composed with the odometry's
inverse (its drift); on hardware the world is not known and world = odom.

The JSON channels use the record vocabulary of images.csv and the database
(docs/records.md) with one difference: **lengths are in metres** (REP-103),
so a field the database calls ``offset_mm`` is ``offset_m`` here. Angles are
in radians everywhere. The vocabulary is the log's schema version
(:data:`LOG_SCHEMA`, in the ``seamtrack`` metadata record; logs without one
are version 1, whose names differed): it changes only with that number, and
``seamtrack replay`` reads every version.

The MCAP metadata record ``seamtrack`` holds the run's description and the
sensor calibration (TOML) the vision used, so that ``seamtrack replay`` can
measure the images again.

Each frame is logged as it comes, on the mission's thread (about 4 ms for a
logged frame with its image, 0.4 ms for one without). A worker thread was
tried and cost more wall time than it saved: the messages are built and the
chunks compressed holding the GIL, and the mission's many small steps then
wait for it (28 % on the stepwise run against 6 % in line, in
benchmarks/bench_records.py).
"""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from seamtrack.records.tolerances import Tolerances

__all__ = ["RunLog", "TOPICS", "SIM_TOPICS", "LOG_SCHEMA", "require_foxglove", "CHUNK_BYTES", "FLUSH_EVERY_S"]

#: The log's vocabulary version. 1 (0.1.0, no ``log_schema`` in the metadata):
#: ``index``, ``theta_deg``, ``l_mm`` ... in mm and degrees. 2: the record
#: vocabulary (``image_idx``, ``theta_rad``, ``offset_m`` ...), lengths in metres.
#: 3: each stripe's reading in ``/seam/measurement`` carries its standard and
#: expanded uncertainties (``gap_u_m``, ``gap_U_m``, ``flush_u_m``, ``flush_U_m``;
#: docs/uncertainty.md); earlier logs read as before, without them.
LOG_SCHEMA = 3

#: Target uncompressed size of the log's chunks. A chunk reaches the file only when it is
#: finished, so this and :data:`FLUSH_EVERY_S` bound what a kill (SIGKILL, a power cut) can
#: cost the log: a logged frame with its image is about 0.55 MB before compression, so a chunk
#: closes every second image at the latest.
CHUNK_BYTES = 1 << 20
#: The open chunk is finished and written out at least this often (wall time) while anything
#: is in it, at a frame boundary: a kill loses at most the frames logged in the last
#: FLUSH_EVERY_S seconds (and the one being logged). Each flush ends a chunk early, which costs
#: a little compression on fast runs; once a second is negligible against a chunk's ~0.3 s fill
#: time on a continuous run (docs/records.md).
FLUSH_EVERY_S = 1.0

TOPICS = {
    "/camera/image": "foxglove.CompressedImage",
    "/camera/calibration": "foxglove.CameraCalibration",
    "/camera/annotations": "foxglove.ImageAnnotations",
    "/tf": "foxglove.FrameTransforms",
    "/seam/map": "foxglove.SceneUpdate",
    "/seam/measurement": "seamtrack.SeamMeasurement",
    "/seam/raw": "seamtrack.Measurement",
    "/robot/command": "seamtrack.Command",
}
SIM_TOPICS = {
    "/world/seam": "foxglove.SceneUpdate",
    "/seam/truth": "seamtrack.SeamTruth",
}

_NUM = {"type": ["number", "null"]}
_METRES = "lengths in metres (REP-103), angles in radians; names as in the results database"
_MEASUREMENT_SCHEMA = {
    "type": "object",
    "title": "seamtrack.SeamMeasurement",
    "description": _METRES,
    "properties": {
        "image_idx": {"type": "integer"},
        "case": {"type": "string"},
        "n_seams": {"type": "integer"},
        "theta_rad": _NUM,
        "offset_m": _NUM,
        "offset_at_o_m": _NUM,
        "gap_m": _NUM,
        "flush_m": _NUM,
        "stripes": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "properties": {
                    "gap_m": _NUM,
                    "flush_m": _NUM,
                    "y_m": _NUM,
                    "gap_u_m": _NUM,
                    "gap_U_m": _NUM,
                    "flush_u_m": _NUM,
                    "flush_U_m": _NUM,
                },
            },
        },
        "vision_ms": _NUM,
    },
}
_TRUTH_SCHEMA = {
    "type": "object",
    "title": "seamtrack.SeamTruth",
    "description": _METRES,
    "properties": {
        "image_idx": {"type": "integer"},
        "true_case": {"type": "string"},
        "true_theta_rad": _NUM,
        "true_offset_m": _NUM,
        "true_offset_at_o_m": _NUM,
        "position_error_m": _NUM,
        "angle_error_rad": _NUM,
    },
}


def require_foxglove() -> Any:
    """The ``foxglove`` module, or an ImportError that says how to get it."""
    try:
        import foxglove
        import foxglove.channels
        import foxglove.mcap
        import foxglove.messages
    except ImportError as exc:
        raise ImportError(
            "MCAP logs and --live need the foxglove-sdk package: pip install foxglove-sdk mcap mcap-protobuf-support"
        ) from exc
    return foxglove


def _quat_z(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def _quat_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    return float(x), float(y), float(z), float(w)


def _r(v: float | None, nd: int = 4) -> float | None:
    return None if v is None else round(float(v), nd)


def _m(v_mm: float | None) -> float | None:
    """Millimetres to metres for the log, to 0.1 µm (well under the gap's resolution)."""
    return None if v_mm is None else round(float(v_mm) / 1000.0, 7)


class RunLog:
    """Writes a run's channels to an MCAP file and/or serves them live.

    Parameters
    ----------
    path : Path or None
        The MCAP file (overwritten); None: live only.
    head : SensorHead
        The calibrated head (projection of seam lines into the image, base→camera).
    sensor_toml : str
        The calibration as TOML text, kept in the log's metadata for replay.
    meta : dict
        Strings describing the run (world, controller, ...), kept in the metadata.
    tolerances : Tolerances or None
        Colours the crossings (in / out of tolerance).
    live : (host, port) or None
        Serve the channels on Foxglove's WebSocket as well.
    world_seams : list of (N, 2) arrays, optional
        Simulation: the true seams (mm, world frame), logged once on /world/seam.
    image_every : int
        Log the frame (with its calibration and full measurement, /seam/raw) of every n-th image
        only; everything else is logged for every image. 1 (every frame) keeps
        the log complete for replay; more saves CPU and disk at high frame rates.
    """

    def __init__(
        self,
        path: Path | None,
        *,
        head: Any,
        sensor_toml: str,
        meta: dict[str, Any],
        tolerances: Tolerances | None = None,
        live: tuple[str, int] | None = None,
        world_seams: list[np.ndarray] | None = None,
        epoch_s: float | None = None,
        image_every: int = 1,
        flush_every_s: float = FLUSH_EVERY_S,
    ) -> None:
        if image_every < 1:
            raise ValueError("image_every must be at least 1")
        if not (math.isfinite(flush_every_s) and flush_every_s > 0):
            raise ValueError("flush_every_s must be a positive number of seconds")
        self.image_every = image_every
        self.flush_every_s = flush_every_s
        fg = require_foxglove()
        from foxglove import channels as ch

        self.fg = fg
        self.path = path
        self.head = head
        self.tol = tolerances
        self.epoch_s = time.time() if epoch_s is None else epoch_s
        self.ctx = fg.Context()
        self.writer = None
        self.server = None
        self.error: Exception | None = None
        self.counts: dict[str, int] = {}
        # the mission's thread logs a frame holding this lock; the flusher finishes the open
        # chunk holding it, so a chunk ends between frames, never inside one
        self._lock = threading.Lock()
        self._dirty = False
        self._closing = threading.Event()
        self._flusher: threading.Thread | None = None
        self.flushes = 0
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            opts = fg.mcap.MCAPWriteOptions(
                compression=fg.mcap.MCAPCompression.Zstd, compression_level=1, chunk_size=CHUNK_BYTES
            )
            self.writer = fg.open_mcap(str(path), allow_overwrite=True, context=self.ctx, writer_options=opts)
            md = {k: str(v) for k, v in meta.items() if v is not None}
            md["epoch_s"] = repr(self.epoch_s)
            md["log_schema"] = str(LOG_SCHEMA)
            self.writer.write_metadata("seamtrack", md)
            self.writer.write_metadata("seamtrack.sensor", {"toml": sensor_toml})
            self.writer.flush()  # the run's description on disk before its first frame
        if live is not None:
            host, port = live
            self.server = fg.start_server(name="seamtrack", host=host, port=port, context=self.ctx)
        c = self.ctx
        self.ch = {
            "/camera/image": ch.CompressedImageChannel("/camera/image", context=c),
            "/camera/calibration": ch.CameraCalibrationChannel("/camera/calibration", context=c),
            "/camera/annotations": ch.ImageAnnotationsChannel("/camera/annotations", context=c),
            "/tf": ch.FrameTransformsChannel("/tf", context=c),
            "/seam/map": ch.SceneUpdateChannel("/seam/map", context=c),
            "/seam/measurement": self._json_channel("/seam/measurement", _MEASUREMENT_SCHEMA),
            "/seam/raw": self._json_channel("/seam/raw", {"type": "object", "title": "seamtrack.Measurement"}),
            "/robot/command": self._json_channel("/robot/command", {"type": "object", "title": "seamtrack.Command"}),
        }
        self.simulated = world_seams is not None
        if world_seams is not None:
            self.ch["/world/seam"] = ch.SceneUpdateChannel("/world/seam", context=c)
            self.ch["/seam/truth"] = self._json_channel("/seam/truth", _TRUTH_SCHEMA)
            self._log_world(world_seams)
        self._last_map_point: tuple[float, float] | None = None
        self._q_base_cam: tuple[float, float, float, float] | None = None
        if self.writer is not None:
            self._flusher = threading.Thread(target=self._flush_loop, name="mcap-flush", daemon=True)
            self._flusher.start()

    def _flush_loop(self) -> None:
        """Every ``flush_every_s``: finish the open chunk if a frame went into it since the last."""
        while not self._closing.wait(self.flush_every_s):
            with self._lock:
                if not self._dirty or self.writer is None or self.error is not None:
                    continue
                try:
                    self.writer.flush()
                except Exception as exc:  # noqa: BLE001 - kept for close() to raise, like a logging failure
                    self.error = exc
                    continue
                self._dirty = False
                self.flushes += 1

    @property
    def port(self) -> int | None:
        return None if self.server is None else self.server.port

    def _json_channel(self, topic: str, schema: dict[str, Any]) -> Any:
        sch = self.fg.Schema(name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode())
        return self.fg.Channel(topic, schema=sch, message_encoding="json", context=self.ctx)

    def _log(self, topic: str, msg: Any, t_ns: int) -> None:
        channel = self.ch[topic]
        if isinstance(msg, dict):
            channel.log(json.dumps(msg, separators=(",", ":")).encode(), log_time=t_ns)
        else:
            channel.log(msg, log_time=t_ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    # --- the mission's hook ---------------------------------------------------
    def on_frame(self, rec: Any, frame: Any) -> None:
        """Log one image and its record (``mission.run_mission(on_frame=...)``); a failure is kept
        for :meth:`close` to raise, and the log stops there: it must never stop the mission.
        Only errors are kept: a KeyboardInterrupt or SystemExit goes on to the mission's
        stop path (docs/stopping.md), never swallowed here."""
        if self.error is not None:
            return
        try:
            with self._lock:
                self._log_image(rec, frame.image)
                self._dirty = True
        except Exception as exc:  # noqa: BLE001 - a failing log must never stop the mission
            self.error = exc

    def close(self) -> None:
        """Finish the file, stop the server; raises what logging hit."""
        self._closing.set()
        if self._flusher is not None:
            self._flusher.join()
            self._flusher = None
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.server is not None:
            self.server.stop()
            self.server = None
        if self.error is not None:
            raise RuntimeError(f"the MCAP log failed: {self.error}") from self.error

    # --- messages ---------------------------------------------------------------
    def _stamp(self, t_s: float) -> Any:
        from foxglove.messages import Timestamp

        return Timestamp.from_epoch_secs(self.epoch_s + t_s)

    def _log_world(self, seams: list[np.ndarray]) -> None:
        from foxglove.messages import Color, LinePrimitive, LinePrimitiveLineType, Point3, SceneEntity, SceneUpdate

        ts = self._stamp(0.0)
        lines = [
            LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                thickness=0.002,
                points=[Point3(x=float(x) / 1000, y=float(y) / 1000, z=0.0) for x, y in s],
                color=Color(r=0.5, g=0.5, b=0.5, a=1.0),
            )
            for s in seams
        ]
        self._log(
            "/world/seam",
            SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id="world", id="seam", lines=lines)]),
            int((self.epoch_s) * 1e9),
        )

    def _verdict_colour(self, gap: float | None, flush: float | None) -> Any:
        from foxglove.messages import Color

        if self.tol is None:
            return Color(r=0.2, g=0.6, b=1.0, a=1.0)
        g, f = self.tol.gap_ok(gap), self.tol.flush_ok(flush)
        if g is False or f is False:
            return Color(r=1.0, g=0.15, b=0.15, a=1.0)
        if g is None:
            return Color(r=1.0, g=0.8, b=0.1, a=1.0)
        return Color(r=0.1, g=0.85, b=0.3, a=1.0)

    def _log_image(self, rec: Any, image: np.ndarray) -> None:
        import cv2
        from foxglove.messages import (
            CameraCalibration,
            CircleAnnotation,
            Color,
            CompressedImage,
            FrameTransform,
            FrameTransforms,
            ImageAnnotations,
            LinePrimitive,
            LinePrimitiveLineType,
            Point2,
            Point3,
            PointsAnnotation,
            PointsAnnotationType,
            Pose,
            Quaternion,
            SceneEntity,
            SceneUpdate,
            SpherePrimitive,
            TextAnnotation,
            Vector3,
        )

        t_ns = int(round((self.epoch_s + rec.t_s) * 1e9))
        ts = self._stamp(rec.t_s)
        m = rec.measurement
        seams = m.seams
        # image ----------------------------------------------------------------
        with_image = rec.index % self.image_every == 0
        if with_image:
            # The frame goes in as a PNG (lossless: replay needs the very pixels) whose rows
            # are SUB-filtered but stored, not deflated: the log's chunks are zstd-compressed
            # anyway, and zstd packs the filtered rows as small as deflate does (a 10-bit
            # 1024 x 256 realistic frame: 233 kB either way) at a third of the CPU (about
            # 2.8 ms against 7.9 ms a frame on this machine). The live WebSocket (--live) has no
            # chunks and gets the stored rows, about 525 kB a frame: meant for a local link.
            ok, png = cv2.imencode(
                ".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB]
            )
            if not ok:
                raise RuntimeError("PNG encoding failed")
            self._log(
                "/camera/image",
                CompressedImage(timestamp=ts, frame_id="camera", data=png.tobytes(), format="png"),
                t_ns,
            )
        cam = self.head.camera
        K = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0]
        if with_image:  # fixed for the run: with each logged frame, which is what it describes
            self._log(
                "/camera/calibration",
                CameraCalibration(
                    timestamp=ts,
                    frame_id="camera",
                    width=cam.width,
                    height=cam.height,
                    distortion_model="plumb_bob",
                    D=list(cam.dist),
                    K=K,
                    R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
                    P=[cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
                ),
                t_ns,
            )
        # annotations ------------------------------------------------------------
        points, circles, texts = [], [], []
        stripe_colour = Color(r=0.0, g=1.0, b=1.0, a=0.8)
        for st in m.stripes:
            px = st.pixels[::4]  # every 4th lit column: the stripe's shape, at a quarter of the cost
            points.append(
                PointsAnnotation(
                    timestamp=ts,
                    type=PointsAnnotationType.Points,
                    thickness=2.0,
                    outline_color=stripe_colour,
                    points=[Point2(x=float(u), y=float(v)) for u, v in px],
                )
            )
        line_colour = Color(r=1.0, g=0.85, b=0.0, a=1.0)
        for line in seams:
            if line.theta is not None and line.crossings:
                xs = [c.x_mm for c in line.crossings]
                x = np.linspace(min(xs) - 12.0, max(xs) + 12.0, 9)
                y = [line.offset_at(float(v)) for v in x]
                if all(v is not None for v in y):
                    uv = self.head.project_base(np.column_stack([x, y, np.zeros_like(x)]))
                    points.append(
                        PointsAnnotation(
                            timestamp=ts,
                            type=PointsAnnotationType.LineStrip,
                            thickness=2.0,
                            outline_color=line_colour,
                            points=[Point2(x=float(u), y=float(v)) for u, v in uv],
                        )
                    )
            for c in line.crossings:
                circles.append(
                    CircleAnnotation(
                        timestamp=ts,
                        position=Point2(x=float(c.pixel[0]), y=float(c.pixel[1])),
                        diameter=14.0,
                        thickness=2.0,
                        outline_color=self._verdict_colour(c.gap_mm, c.flush_mm),
                    )
                )
        first = seams[0] if seams else None
        label = f"#{rec.index} {m.case}"
        if first is not None:
            if first.theta is not None:
                label += f"  θ {math.degrees(first.theta):.2f}°"
            if first.offset_mm is not None:
                label += f"  l {first.offset_mm:+.2f} mm"
        texts.append(
            TextAnnotation(
                timestamp=ts,
                position=Point2(x=8.0, y=20.0),
                text=label,
                font_size=16.0,
                text_color=Color(r=1, g=1, b=1, a=1),
                background_color=Color(r=0, g=0, b=0, a=0.6),
            )
        )
        self._log("/camera/annotations", ImageAnnotations(circles=circles, points=points, texts=texts), t_ns)
        # transforms ---------------------------------------------------------------
        odo = rec.odometry.pose

        def tf(
            parent: str, child: str, x_mm: float, y_mm: float, z_mm: float, q: tuple[float, float, float, float]
        ) -> Any:
            return FrameTransform(
                timestamp=ts,
                parent_frame_id=parent,
                child_frame_id=child,
                translation=Vector3(x=x_mm / 1000, y=y_mm / 1000, z=z_mm / 1000),
                rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
            )

        if rec.truth is not None:
            T_wo = rec.truth.pose @ odo.inverse()
            w_o = tf("world", "odom", T_wo.x, T_wo.y, 0.0, _quat_z(T_wo.yaw))
        else:
            w_o = tf("world", "odom", 0.0, 0.0, 0.0, (0.0, 0.0, 0.0, 1.0))
        T = self.head.T_base_cam
        if self._q_base_cam is None:  # the mount is fixed: once
            self._q_base_cam = _quat_matrix(T.R)
        b_c = tf("base", "camera", float(T.t[0]), float(T.t[1]), float(T.t[2]), self._q_base_cam)
        self._log(
            "/tf", FrameTransforms(transforms=[w_o, tf("odom", "base", odo.x, odo.y, 0.0, _quat_z(odo.yaw)), b_c]), t_ns
        )
        # the seam as mapped -----------------------------------------------------------
        c_, s_ = math.cos(odo.yaw), math.sin(odo.yaw)
        spheres: list[Any] = []
        lines: list[Any] = []
        for line in seams:
            for c in line.crossings:
                ox, oy = odo.x + c_ * c.x_mm - s_ * c.y_mm, odo.y + s_ * c.x_mm + c_ * c.y_mm
                spheres.append(
                    SpherePrimitive(
                        pose=Pose(position=Vector3(x=ox / 1000, y=oy / 1000, z=0.0), orientation=Quaternion(w=1.0)),
                        size=Vector3(x=0.004, y=0.004, z=0.004),
                        color=self._verdict_colour(c.gap_mm, c.flush_mm),
                    )
                )
        if first is not None and first.crossings:
            c0 = first.crossings[-1]
            p = (odo.x + c_ * c0.x_mm - s_ * c0.y_mm, odo.y + s_ * c0.x_mm + c_ * c0.y_mm)
            if self._last_map_point is not None and math.dist(p, self._last_map_point) < 200.0:
                lines.append(
                    LinePrimitive(
                        type=LinePrimitiveLineType.LineStrip,
                        thickness=0.002,
                        points=[Point3(x=q[0] / 1000, y=q[1] / 1000, z=0.0) for q in (self._last_map_point, p)],
                        color=Color(r=1.0, g=0.85, b=0.0, a=1.0),
                    )
                )
            self._last_map_point = p
        self._log(
            "/seam/map",
            SceneUpdate(
                entities=[
                    SceneEntity(timestamp=ts, frame_id="odom", id=f"seam/{rec.index}", spheres=spheres, lines=lines)
                ]
            ),
            t_ns,
        )
        # plottable figures, the full measurement, the command ----------------------------
        gaps = [c.gap_mm for s in seams[:1] for c in s.crossings if c.gap_mm is not None]
        flushes = [c.flush_mm for s in seams[:1] for c in s.crossings if c.flush_mm is not None]
        self._log(
            "/seam/measurement",
            {
                "image_idx": rec.index,
                "case": m.case,
                "n_seams": len(seams),
                "theta_rad": None if first is None else _r(first.theta, 6),
                "offset_m": None if first is None else _m(first.offset_mm),
                "offset_at_o_m": None if first is None else _m(first.offset_at_o_mm),
                "gap_m": _m(float(np.mean(gaps))) if gaps else None,
                "flush_m": _m(float(np.mean(flushes))) if flushes else None,
                "stripes": {
                    c.stripe: {"gap_m": _m(c.gap_mm), "flush_m": _m(c.flush_mm), "y_m": _m(c.y_mm), **_uncertainty_m(c)}
                    for c in (first.crossings if first is not None else ())
                },
                "vision_ms": _r(rec.vision_ms, 3) if math.isfinite(rec.vision_ms) else None,
            },
            t_ns,
        )
        if with_image:
            raw = m.to_json()
            raw.pop("timing_ms", None)
            raw["image_idx"] = rec.index
            self._log("/seam/raw", raw, t_ns)
        from seamtrack.records.recorder import decision_json

        d = rec.decision
        self._log(
            "/robot/command",
            {
                "image_idx": rec.index,
                "actions": decision_json(d),
                "note": d.note,
                "search": d.search,
                "finished": d.finished,
                "lost": d.lost,
                # the legs' directions of travel the map knew (odom, rad): the flush's stored sign
                "travel_headings_rad": list(d.travel_headings),
            },
            t_ns,
        )
        if self.simulated and rec.truth is not None:
            truth = rec.truth
            ts0 = truth.seams[0] if truth.seams else None
            self._log(
                "/seam/truth",
                {
                    "image_idx": rec.index,
                    "true_case": truth.case,
                    "true_theta_rad": None if ts0 is None else _r(ts0.theta, 6),
                    "true_offset_m": None if ts0 is None else _m(ts0.offset_mm),
                    "true_offset_at_o_m": None if ts0 is None else _m(ts0.offset_at_o_mm),
                    "position_error_m": None
                    if ts0 is None or first is None or first.offset_mm is None
                    else _m(first.offset_mm - ts0.offset_mm),
                    "angle_error_rad": None
                    if ts0 is None or first is None or first.theta is None
                    else _r(first.theta - ts0.theta, 6),
                },
                t_ns,
            )


def _uncertainty_m(c: Any) -> dict[str, float | None]:
    """A crossing's u and U of gap and flush, in metres (None where not evaluated)."""
    out: dict[str, float | None] = {}
    for name, u in (("gap", c.gap_u), ("flush", c.flush_u)):
        out[f"{name}_u_m"] = None if u is None else _m(u.u_mm)
        out[f"{name}_U_m"] = None if u is None else _m(u.U_mm)
    return out
