"""One function builds the diagram for a task: G1 + scene in a MultibodyPlant (SAP, 5 ms), the
whole-body layer, the commander, the head camera and its recorder.

Commanders (``policy``): ``"expert"`` (the task's ScriptedExpert -> whole-body layer), or a learned
policy ``"rolling" | "joint" | "fast"``: head camera + robot state -> RollingWamPolicy (78-d action)
-> SonicDecoder (50 Hz) -> whole-body layer, with loggers for the executed actions and the decoded
body targets. A learned policy needs a ``PolicyConfig`` (checkpoint, or ``untrained=True``)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from rwam_drake import robots
from rwam_drake.systems.camera import FrameRecorder, add_head_camera
from rwam_drake.systems.expert import ScriptedExpert
from rwam_drake.systems.whole_body import WholeBodyLayer
from rwam_drake.tasks import make_task
from rwam_drake.tasks.base import RobotSummary, Task

PELVIS_HEIGHT_M = 0.757  # feet flat on the ground in the default pose
POLICIES = ("expert", "expert_latent", "rolling", "joint", "fast")
LEARNED_POLICIES = ("rolling", "joint", "fast")


@dataclass
class PolicyConfig:
    """How a learned policy is made. ``checkpoint``: a ``rwam_drake.wam.save_checkpoint`` directory;
    without one, ``untrained=True`` must be set (a seeded random initialisation runs). ``latency``:
    None (chunks take effect at once), ``"measured"`` (their wall-clock compute time) or seconds.
    ``instruction`` defaults to the task's; ``noise_seed`` to the episode seed."""
    checkpoint: str | None = None
    untrained: bool = False
    latency: object = None
    instruction: str | None = None
    noise_seed: int | None = None
    threads: int = 1
    codec_dir: str | None = None   # default: weights/codec
    vision_dir: str | None = None  # default: weights/vision


@dataclass
class WorldConfig:
    # 5 ms: the plant's cost is per step, and the grasps hold at this step (every expert was re-evaluated
    # at it); 2.2x faster than 2 ms side by side. It divides the 100 Hz layer's, the 50 Hz decoder's and
    # the 10 Hz camera/policy periods, so every update falls on a plant step.
    time_step_s: float = 0.005
    camera: bool = True
    camera_period_s: float = 0.1
    keep_frames: bool = True
    weld_pelvis: bool = False  # debugging only: never the default
    meshcat: bool = False


@dataclass
class World:
    task: Task
    diagram: object
    plant: object
    scene_graph: object
    instance: object
    layer: WholeBodyLayer
    commander: object
    recorder: FrameRecorder | None
    meshcat: object = None
    extras: dict = field(default_factory=dict)
    policy: object = None         # RollingWamPolicy (learned policies)
    decoder: object = None        # SonicDecoder (learned policies)
    action_logger: object = None  # VectorLogSink of the executed 78-d actions (every 0.1 s)
    target_logger: object = None  # VectorLogSink of the decoded 29 body targets (50 Hz)

    def robot_summary(self, root_context) -> RobotSummary:
        pc = self.plant.GetMyContextFromRoot(root_context)
        X = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("torso_link", self.instance))
        Xp = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("pelvis", self.instance))
        tilt = float(np.arccos(np.clip(X.rotation().matrix()[2, 2], -1.0, 1.0)))
        return RobotSummary(Xp.translation().copy(), tilt)

    def object_poses(self, root_context) -> dict[str, np.ndarray]:
        return self.task.object_poses(self.plant, self.plant.GetMyContextFromRoot(root_context))


def build_world(task: str | Task, seed: int = 0, config: WorldConfig | None = None, policy: str = "expert",
                plan=None, policy_config: PolicyConfig | None = None) -> World:
    """The diagram for ``task`` with seed ``seed``. ``plan`` overrides the expert's plan (tests).
    ``policy_config`` configures a learned ``policy``."""
    config = config or WorldConfig()
    if policy not in POLICIES:
        raise KeyError(f"unknown policy {policy!r}; valid policies: {', '.join(POLICIES)}")
    if policy in LEARNED_POLICIES:
        if not config.camera:
            raise ValueError(f"policy {policy!r} needs the head camera: WorldConfig.camera must be True")
        # load (and validate) everything before building anything
        from rwam_drake.systems.policy import load_policy_model
        policy_config = policy_config or PolicyConfig()
        model, model_info = load_policy_model(policy_config.checkpoint, policy_config.untrained,
                                              seed if policy_config.noise_seed is None else policy_config.noise_seed)
    task = make_task(task, seed) if isinstance(task, str) else task
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=config.time_step_s, discrete_contact_approximation="sap"), builder)
    instance = robots.add_g1(plant, scene_graph, weld_pelvis=config.weld_pelvis, pelvis_height=PELVIS_HEIGHT_M)
    task.add_to_plant(plant)
    plant.Finalize()

    layer = builder.AddSystem(WholeBodyLayer(plant, instance))
    layer.set_name("whole_body_layer")
    builder.Connect(plant.get_state_output_port(instance), layer.GetInputPort("robot_state"))
    builder.Connect(layer.GetOutputPort("desired_state"), plant.get_desired_state_input_port(instance))
    builder.Connect(layer.GetOutputPort("feedforward_torque_Nm"), plant.get_actuation_input_port(instance))

    camera = add_head_camera(builder, plant, scene_graph, instance) if config.camera else None
    pol = decoder = action_logger = target_logger = None
    extras = {}
    if policy == "expert":
        plan = task.make_expert_plan(task.initial_object_poses()) if plan is None else plan
        commander = builder.AddSystem(ScriptedExpert(plant, instance, plan))
        commander.set_name("scripted_expert")
        builder.Connect(plant.get_state_output_port(instance), commander.GetInputPort("robot_state"))
        targets_source = commander
    elif policy == "expert_latent":
        from pydrake.systems.primitives import LogVectorOutput
        from rwam_drake.codec import load_codec
        from rwam_drake.systems.expert_latent import ExpertLatentCommander
        from rwam_drake.systems.sonic import SonicDecoder
        plan = task.make_expert_plan(task.initial_object_poses()) if plan is None else plan
        codec = load_codec((policy_config or PolicyConfig()).codec_dir)[0]
        commander = builder.AddSystem(ExpertLatentCommander(ScriptedExpert(plant, instance, plan), codec))
        commander.set_name("expert_latent_commander")
        decoder = builder.AddSystem(SonicDecoder(plant, instance, codec))
        decoder.set_name("sonic_decoder")
        builder.Connect(plant.get_state_output_port(instance), commander.GetInputPort("robot_state"))
        builder.Connect(decoder.GetOutputPort("body_targets_rad"), commander.GetInputPort("current_command_rad"))
        builder.Connect(commander.GetOutputPort("action"), decoder.GetInputPort("action"))
        builder.Connect(commander.GetOutputPort("action_stamp"), decoder.GetInputPort("action_stamp"))
        builder.Connect(plant.get_state_output_port(instance), decoder.GetInputPort("robot_state"))
        action_logger = LogVectorOutput(commander.GetOutputPort("action"), builder, 0.1)
        action_logger.set_name("action_logger")
        targets_source = decoder
    else:
        from pydrake.systems.primitives import LogVectorOutput
        from rwam_drake.codec import load_codec
        from rwam_drake.systems.policy import CONTROL_PERIOD_S, RollingWamPolicy
        from rwam_drake.systems.sonic import SonicDecoder
        from rwam_drake.vision import load_vision
        noise_seed = seed if policy_config.noise_seed is None else policy_config.noise_seed
        pol = builder.AddSystem(RollingWamPolicy(
            plant, instance, model, policy_config.instruction or task.instruction, method=policy, seed=noise_seed,
            latency=policy_config.latency, vision=load_vision(policy_config.vision_dir)[0],
            threads=policy_config.threads))
        pol.set_name(f"{policy}_wam_policy")
        decoder = builder.AddSystem(SonicDecoder(plant, instance, load_codec(policy_config.codec_dir)[0]))
        decoder.set_name("sonic_decoder")
        builder.Connect(camera.color_image_output_port(), pol.GetInputPort("camera_image"))
        builder.Connect(plant.get_state_output_port(instance), pol.GetInputPort("robot_state"))
        builder.Connect(pol.GetOutputPort("action"), decoder.GetInputPort("action"))
        builder.Connect(pol.GetOutputPort("action_stamp"), decoder.GetInputPort("action_stamp"))
        builder.Connect(plant.get_state_output_port(instance), decoder.GetInputPort("robot_state"))
        action_logger = LogVectorOutput(pol.GetOutputPort("action"), builder, CONTROL_PERIOD_S)
        action_logger.set_name("action_logger")
        target_logger = LogVectorOutput(decoder.GetOutputPort("body_targets_rad"), builder, decoder.period_s)
        target_logger.set_name("body_target_logger")
        commander, targets_source = pol, decoder
        extras["policy_info"] = model_info
    builder.Connect(targets_source.GetOutputPort("body_targets_rad"), layer.GetInputPort("body_targets_rad"))
    builder.Connect(targets_source.GetOutputPort("hand_targets_rad"), layer.GetInputPort("hand_targets_rad"))

    recorder = None
    # A learned policy renders when it replans; the 10 Hz recorder (a render every 0.1 s) runs for the
    # expert as before, and for a learned policy only when its frames are kept (e.g. --video).
    if camera is not None and (policy in ("expert", "expert_latent") or config.keep_frames):
        recorder = builder.AddSystem(FrameRecorder(config.camera_period_s, keep=config.keep_frames))
        recorder.set_name("frame_recorder")
        builder.Connect(camera.color_image_output_port(), recorder.get_input_port(0))

    meshcat = None
    if config.meshcat:
        from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer
        meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))  # loopback only
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)

    diagram = builder.Build()
    diagram.set_name(f"g1_{task.name}")
    return World(task, diagram, plant, scene_graph, instance, layer, commander, recorder, meshcat, extras,
                 pol, decoder, action_logger, target_logger)


def initialize(world: World, root_context) -> None:
    """Robot in its standing pose on the ground, objects at the task's seeded initial poses."""
    plant = world.plant
    pc = plant.GetMyMutableContextFromRoot(root_context)
    q0 = robots.default_joint_positions()
    for name, value in zip(robots.ROBOT_JOINTS, q0):
        plant.GetJointByName(name, world.instance).set_angle(pc, value)
    if plant.GetBodyByName("pelvis", world.instance).is_floating_base_body():
        plant.SetFreeBodyPose(pc, plant.GetBodyByName("pelvis", world.instance), RigidTransform([0, 0, PELVIS_HEIGHT_M]))
    world.task.set_initial_state(plant, pc)
