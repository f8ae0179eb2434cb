"""The head camera (an RgbdSensor on the G1's d435_link) and a 10 Hz frame recorder."""
from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraConfig, ImageRgba8U, RgbdSensor

from rwam_drake.g1 import IMAGE_HEIGHT as HEIGHT, IMAGE_WIDTH as WIDTH  # noqa: E402


def add_head_camera(builder, plant, scene_graph, instance, config: CameraConfig) -> RgbdSensor:
    """An RgbdSensor on d435_link looking along the link's x axis (tilted down at the table). ``config``
    (Drake's ``CameraConfig``: size, focal length, clipping, renderer, name) gives the cameras; the mount is
    the station's. Unlike ``ApplyCameraConfig`` the sensor is not sampled at ``fps``: it renders only when
    a system asks for an image (the policy when it replans, the frame recorder every 1 / fps)."""
    if not scene_graph.HasRenderer(config.renderer_name):
        scene_graph.AddRenderer(config.renderer_name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    color, depth = config.MakeCameras()
    # Camera frame: z forward (link x), x right (link -y), y down (link -z).
    R_link_camera = RotationMatrix(np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float))
    frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName("torso_link", instance).index())
    # d435_link is welded to torso_link; its pose in the torso is the same in every configuration.
    X_torso_link = plant.CalcRelativeTransform(plant.CreateDefaultContext(),
                                               plant.GetFrameByName("torso_link", instance),
                                               plant.GetFrameByName("d435_link", instance))
    # The lens sits ~4 cm in front of the mount, outside the head shell.
    X_link_camera = RigidTransform(R_link_camera, [0.04, 0.0, 0.0])
    sensor = builder.AddSystem(RgbdSensor(frame, X_torso_link @ X_link_camera, color, depth))
    sensor.set_name(config.name)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


class FrameLog:
    """Frames (RGB uint8, HxWx3) and the times they were seen. Copying a log (Drake clones abstract state
    at every update) copies the lists, not the frames."""

    def __init__(self, frames=(), times=()):
        self.frames, self.times = list(frames), list(times)

    def __deepcopy__(self, memo):
        return FrameLog(self.frames, self.times)


class FrameRecorder(LeafSystem):
    """Samples the head camera every ``period_s`` (at 0, period, 2 period, ...: the frame each 10 Hz decision
    sees) and, with ``keep``, keeps the frames in its Context (``frames(context)``). Rendering happens only
    when this system asks, so the camera costs nothing between samples."""

    def __init__(self, period_s: float = 0.1, keep: bool = True):
        super().__init__()
        self.DeclareAbstractInputPort("rgba_image", _rgba_model())
        self.keep = keep
        self._log = self.DeclareAbstractState(Value(FrameLog()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._sample)

    def _sample(self, context, state):
        img = self.get_input_port(0).Eval(context)
        rgb = np.array(img.data[:, :, :3], copy=True)
        if self.keep:
            log = context.get_abstract_state(self._log).get_value()
            state.get_mutable_abstract_state(self._log).set_value(
                FrameLog(log.frames + [rgb], log.times + [context.get_time()]))

    def frames(self, root_context) -> list[np.ndarray]:
        """The frames kept in ``root_context`` (the diagram's, or this system's own)."""
        return self._log_in(root_context).frames

    def times(self, root_context) -> list[float]:
        return self._log_in(root_context).times

    def _log_in(self, root_context) -> FrameLog:
        return self.GetMyContextFromRoot(root_context).get_abstract_state(self._log).get_value()


def _rgba_model():
    return Value(ImageRgba8U(WIDTH, HEIGHT))


def read_mp4(path) -> list[np.ndarray]:
    """All frames of a video file, as OpenCV reads them (BGR uint8, HxWx3)."""
    import cv2
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            return frames
        frames.append(f)


def write_mp4(path, frames: list[np.ndarray], fps: float = 10.0) -> None:
    """Write RGB frames as an mp4 (mpeg4 'mp4v': the codec the opencv wheel has), atomically."""
    import cv2
    from rwam_drake.io import atomic_write
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    h, w = frames[0].shape[:2]

    def write(tmp):
        writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        if not writer.isOpened():
            raise RuntimeError(f"{path}: cv2.VideoWriter could not open an mp4v writer")
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
        writer.release()
    atomic_write(path, write, suffix=".mp4")
