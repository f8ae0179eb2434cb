"""One function builds a scenario's diagram: G1 + task scene in a MultibodyPlant (SAP), the whole-body
layer, the head camera and its recorder, and the scenario's commander.

Commanders (``Scenario.commander``, a typed config), each added by its own ``add_*`` function:

* ``expert``: the task's ``ScriptedExpert`` -> whole-body layer;
* ``expert_latent``: the expert through the motion-latent codec: ``ExpertLatentCommander`` (78-d action)
  -> ``SonicDecoder`` -> whole-body layer (the path demonstrations take);
* ``rolling`` / ``joint`` / ``fast``: head camera + robot state -> ``RollingWamPolicy`` (78-d action) ->
  ``SonicDecoder`` (50 Hz) -> whole-body layer.

Loggers record the robot's state (every 0.1 s), the executed actions (every 0.1 s), the decoded body
targets (50 Hz) and, for a learned policy, its sampler cycles.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink
from pydrake.systems.sensors import RgbdSensor

from rwam_drake import g1, robots
from rwam_drake.scenario import POLICIES, Scenario, WorldConfig, plant_config
from rwam_drake.systems.camera import FrameRecorder, add_head_camera
from rwam_drake.systems.whole_body import WholeBodyLayer
from rwam_drake.tasks import make_task
from rwam_drake.tasks.base import RobotSummary, Task


@dataclass(kw_only=True)
class World:
    scenario: Scenario
    task: Task
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    instance: ModelInstanceIndex
    layer: WholeBodyLayer
    commander: LeafSystem                    # what drives the layer (directly or through the decoder)
    camera: RgbdSensor | None = None
    recorder: FrameRecorder | None = None
    state_logger: VectorLogSink | None = None   # the G1 instance state (every 0.1 s: what each decision saw)
    plant_state_logger: VectorLogSink | None = None  # the whole plant's state, objects included (every 0.1 s)
    decoder: LeafSystem | None = None        # SonicDecoder (expert_latent and learned policies)
    policy: LeafSystem | None = None         # RollingWamPolicy (learned policies)
    action_logger: VectorLogSink | None = None  # the executed 78-d actions (every 0.1 s)
    target_logger: VectorLogSink | None = None  # the decoded 29 body targets (50 Hz)
    replan_logger: VectorLogSink | None = None  # the policy's ``replan`` port (every 0.1 s)
    label_logger: VectorLogSink | None = None   # expert_latent: the clean expert actions (every 0.1 s)
    meshcat: Meshcat | None = None
    policy_info: dict | None = None          # where the learned model came from ({"untrained": ...})
    on_plan_logger: VectorLogSink | None = None  # expert_latent, perturbed: the on-plan actions (every 0.1 s)
    plan_target_logger: VectorLogSink | None = None  # expert_latent, perturbed: the plan's joint targets (0.1 s)
    lcm: object | None = None                # with Meshcat: the in-process LCM its visualizers hold by reference

    def robot_summary(self, root_context) -> RobotSummary:
        pc = self.plant.GetMyContextFromRoot(root_context)
        X = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("torso_link", self.instance))
        Xp = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("pelvis", self.instance))
        tilt = float(np.arccos(np.clip(X.rotation().matrix()[2, 2], -1.0, 1.0)))
        return RobotSummary(Xp.translation().copy(), tilt)

    def object_poses(self, root_context) -> dict[str, np.ndarray]:
        return self.task.object_poses(self.plant, self.plant.GetMyContextFromRoot(root_context))


@dataclass
class Station:
    """What the commanders are wired to."""
    builder: DiagramBuilder
    scenario: Scenario
    task: Task
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    camera: RgbdSensor | None


@dataclass
class Commander:
    """What an ``add_*`` function added: ``targets_source`` has the ``body_targets_rad`` /
    ``hand_targets_rad`` outputs the whole-body layer takes."""
    system: LeafSystem
    targets_source: LeafSystem
    decoder: LeafSystem | None = None
    policy: LeafSystem | None = None
    action_logger: VectorLogSink | None = None
    target_logger: VectorLogSink | None = None
    replan_logger: VectorLogSink | None = None
    policy_info: dict | None = None
    label_logger: VectorLogSink | None = None
    on_plan_logger: VectorLogSink | None = None
    plan_target_logger: VectorLogSink | None = None


def _robot_state(st: Station):
    return st.plant.get_state_output_port(st.instance)


def _planner(st: Station, shift_m=(0.0, 0.0, 0.0)):
    """The expert's plan from the objects' initial poses, shifted by the commander's ``plan_offset_m``
    (and ``shift_m``) and its grasps loosened by ``grip_slack_m`` / ``grip_yaw_rad`` (zero by default):
    probes of how much localization and grasp error the expert tolerates."""
    from rwam_drake.planner import ExpertPlanner, loosen_grip
    poses = st.task.initial_object_poses()
    c = st.scenario.commander
    offset = np.asarray(c.plan_offset_m, float) + np.asarray(shift_m, float)
    if offset.any():
        poses = {name: T.copy() for name, T in poses.items()}
        for T in poses.values():
            T[:3, 3] += offset
    return ExpertPlanner(loosen_grip(st.task.make_expert_plan(poses), c.grip_slack_m, c.grip_yaw_rad))


def add_decoder(st: Station, action_source: LeafSystem, codec) -> tuple[LeafSystem, VectorLogSink, VectorLogSink]:
    """SonicDecoder fed by ``action_source``'s ``action`` / ``action_stamp``, with loggers for the
    executed actions (0.1 s) and the decoded body targets (50 Hz)."""
    from rwam_drake.systems.sonic import SonicDecoder
    b = st.builder
    decoder = b.AddSystem(SonicDecoder(st.plant, st.instance, codec))
    decoder.set_name("sonic_decoder")
    b.Connect(action_source.GetOutputPort("action"), decoder.GetInputPort("action"))
    b.Connect(action_source.GetOutputPort("action_stamp"), decoder.GetInputPort("action_stamp"))
    b.Connect(_robot_state(st), decoder.GetInputPort("robot_state"))
    action_logger = LogVectorOutput(action_source.GetOutputPort("action"), b, g1.CONTROL_PERIOD_S)
    action_logger.set_name("action_logger")
    target_logger = LogVectorOutput(decoder.GetOutputPort("body_targets_rad"), b, decoder.period_s)
    target_logger.set_name("body_target_logger")
    return decoder, action_logger, target_logger


def add_expert(st: Station) -> Commander:
    from rwam_drake.systems.expert import ScriptedExpert
    expert = st.builder.AddSystem(ScriptedExpert(st.plant, st.instance, _planner(st)))
    expert.set_name("scripted_expert")
    st.builder.Connect(_robot_state(st), expert.GetInputPort("robot_state"))
    return Commander(expert, expert)


def add_expert_latent(st: Station) -> Commander:
    from rwam_drake.codec import load_codec
    from rwam_drake.systems.expert_latent import ExpertLatentCommander
    from rwam_drake.planner import MotionNoise
    codec = load_codec(st.scenario.commander.codec_dir)[0]
    pt = st.scenario.commander.perturbation
    noise = None
    planner = _planner(st)
    if max(pt.arms_rad, pt.waist_rad, pt.legs_rad) > 0:  # arm noise only in free motion: grasps tolerate a few mm
        noise = MotionNoise.from_groups(pt.arms_rad, pt.waist_rad, pt.legs_rad,
                                        st.scenario.seed if pt.seed is None else pt.seed, pt.ramp_s,
                                        arm_gate=planner.free_motion_gate)
    shifted = None
    if pt.layout_shift_m > 0:
        shifted = _planner(st, np.r_[pt.layout_offset_m(st.scenario.seed), 0.0])
    commander = st.builder.AddSystem(ExpertLatentCommander(st.plant, st.instance, planner, codec, noise=noise,
                                                           shifted=shifted))
    commander.set_name("expert_latent_commander")
    st.builder.Connect(_robot_state(st), commander.GetInputPort("robot_state"))
    decoder, action_logger, target_logger = add_decoder(st, commander, codec)
    st.builder.Connect(decoder.GetOutputPort("body_targets_rad"), commander.GetInputPort("current_command_rad"))
    label_logger = LogVectorOutput(commander.GetOutputPort("expert_action"), st.builder, g1.CONTROL_PERIOD_S)
    label_logger.set_name("expert_action_logger")
    on_plan_logger = plan_target_logger = None
    if pt.active:  # unperturbed, the on-plan actions are the labels
        on_plan_logger = LogVectorOutput(commander.GetOutputPort("on_plan_action"), st.builder, g1.CONTROL_PERIOD_S)
        on_plan_logger.set_name("on_plan_action_logger")
    if pt.active or st.scenario.commander.plan_labels:
        plan_target_logger = LogVectorOutput(commander.GetOutputPort("plan_targets"), st.builder, g1.CONTROL_PERIOD_S)
        plan_target_logger.set_name("plan_target_logger")
    return Commander(commander, decoder, decoder, action_logger=action_logger, target_logger=target_logger,
                     label_logger=label_logger, on_plan_logger=on_plan_logger, plan_target_logger=plan_target_logger)


def replay_actions(cfg, task: str, seed: int) -> np.ndarray:
    """The (T, 78) actions a ``ReplayConfig`` plays: the episode's, smoothed and noised as configured."""
    from rwam_drake import dataset
    from rwam_drake.windows import smooth_latents
    episodes = dataset.load_episodes(cfg.data)
    if not 0 <= cfg.episode < len(episodes):
        raise ValueError(f"scenario field 'replay.episode': {cfg.data} holds episodes 0-{len(episodes) - 1}, not {cfg.episode}")
    ep = episodes[cfg.episode]
    want = (ep.meta.get("task_name"), ep.meta.get("seed"))
    if want != (task, seed):
        raise ValueError(f"scenario fields 'task'/'seed' ({task}, {seed}) differ from episode {cfg.episode}'s "
                         f"({want[0]}, {want[1]}): a replay runs in the scene it was recorded in")
    if cfg.targets:
        from rwam_drake.windows import target_labels
        return target_labels(ep).astype(np.float64)
    actions = smooth_latents(np.asarray(ep.actions, np.float64), cfg.smooth_actions)
    if cfg.noise_std > 0:
        std = np.concatenate([e.actions for e in episodes]).std(0)
        rng = np.random.default_rng([int(cfg.noise_seed), int(cfg.episode)])
        actions = actions.copy()
        actions[:, g1.ACTION_LATENT] += cfg.noise_std * std[g1.ACTION_LATENT] * rng.standard_normal(
            (len(actions), g1.LATENT_SIZE))
    return actions


def add_replay(st: Station) -> Commander:
    from rwam_drake.codec import load_codec
    from rwam_drake.systems.replay import ActionReplay
    sc = st.scenario
    codec = load_codec(sc.commander.codec_dir)[0]
    replay = st.builder.AddSystem(ActionReplay(replay_actions(sc.commander, sc.task, sc.seed),
                                               codec=codec if sc.commander.targets else None))
    replay.set_name("action_replay")
    decoder, action_logger, target_logger = add_decoder(st, replay, codec)
    if sc.commander.targets:
        st.builder.Connect(decoder.GetOutputPort("body_targets_rad"), replay.GetInputPort("body_command_rad"))
    return Commander(replay, decoder, decoder, action_logger=action_logger, target_logger=target_logger)


def add_wam_policy(st: Station) -> Commander:
    """A learned policy (Rolling-WAM or a baseline, ``PolicyConfig.method``) on the head camera."""
    from rwam_drake.codec import load_codec
    from rwam_drake.policy import load_policy
    from rwam_drake.systems.policy import RollingWamPolicy
    sc, cfg, b = st.scenario, st.scenario.commander, st.builder
    noise_seed = sc.seed if cfg.noise_seed is None else cfg.noise_seed
    codec = load_codec(cfg.codec_dir)[0]  # the decoder's too
    runtime = load_policy(cfg.checkpoint, cfg.instruction or st.task.instruction, noise_seed, untrained=cfg.untrained,
                          method=cfg.method, codec=codec, codec_dir=cfg.codec_dir, vision_dir=cfg.vision_dir,
                          latency_ms=cfg.latency_ms, asynchronous=cfg.asynchronous, window=cfg.window,
                          num_steps=cfg.num_steps, noise_scale=cfg.noise_scale, align_async=cfg.align_async,
                          imagination=cfg.imagination)
    info = runtime.source
    policy = b.AddSystem(RollingWamPolicy(st.plant, st.instance, runtime))
    policy.set_name(f"{cfg.method}_wam_policy")
    b.Connect(st.camera.color_image_output_port(), policy.GetInputPort("camera_image"))
    b.Connect(_robot_state(st), policy.GetInputPort("robot_state"))
    decoder, action_logger, target_logger = add_decoder(st, policy, codec)
    b.Connect(decoder.GetOutputPort("body_targets_rad"), policy.GetInputPort("body_command_rad"))
    replan_logger = LogVectorOutput(policy.GetOutputPort("replan"), b, g1.CONTROL_PERIOD_S)
    replan_logger.set_name("replan_logger")
    return Commander(policy, decoder, decoder, policy, action_logger, target_logger, replan_logger, info)


COMMANDERS: dict[str, Callable[[Station], Commander]] = {
    "expert": add_expert, "expert_latent": add_expert_latent, "replay": add_replay,
    "rolling": add_wam_policy, "joint": add_wam_policy, "fast": add_wam_policy,
}
assert tuple(COMMANDERS) == POLICIES


def export_ports(builder: DiagramBuilder, plant: MultibodyPlant, instance, camera, cmd: Commander) -> None:
    """The station's named output ports, for a diagram built into a larger one (or probed in a notebook):
    the robot's and the whole plant's state, the head camera's image, and what the commander sends."""
    builder.ExportOutput(plant.get_state_output_port(instance), "robot_state")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    if camera is not None:
        builder.ExportOutput(camera.color_image_output_port(), "head_camera_rgba")
    for name in ("action", "body_targets_rad", "hand_targets_rad"):
        source = cmd.system if cmd.system.HasOutputPort(name) else cmd.targets_source
        if source.HasOutputPort(name):
            builder.ExportOutput(source.GetOutputPort(name), name)


def build_world(scenario: Scenario, task: Task | None = None) -> World:
    """The diagram of ``scenario``. ``task``: a ``Task`` object to use instead of the registry's
    ``make_task(scenario.task, scenario.seed, scenario.layout_scale)`` (a task defined outside the package)."""
    scenario.validate()
    config: WorldConfig = scenario.world
    task = make_task(scenario.task, scenario.seed, scenario.layout_scale) if task is None else task
    builder = DiagramBuilder()
    plant_cfg = config.plant if config.plant is not None else plant_config(task)
    plant, scene_graph = AddMultibodyPlant(plant_cfg, builder)
    instance = robots.add_g1(plant, scene_graph, weld_pelvis=config.weld_pelvis)
    task.add_to_plant(plant)
    plant.Finalize()

    layer = builder.AddSystem(WholeBodyLayer(plant, instance))
    layer.set_name("whole_body_layer")
    builder.Connect(plant.get_state_output_port(instance), layer.GetInputPort("robot_state"))
    builder.Connect(layer.GetOutputPort("desired_state"), plant.get_desired_state_input_port(instance))
    builder.Connect(layer.GetOutputPort("feedforward_torque_Nm"), plant.get_actuation_input_port(instance))

    state_logger = LogVectorOutput(plant.get_state_output_port(instance), builder, g1.CONTROL_PERIOD_S)
    state_logger.set_name("state_logger")
    plant_state_logger = LogVectorOutput(plant.get_state_output_port(), builder, g1.CONTROL_PERIOD_S)
    plant_state_logger.set_name("plant_state_logger")
    camera = add_head_camera(builder, plant, scene_graph, instance, config.head_camera) if config.camera else None
    station = Station(builder, scenario, task, plant, instance, camera)
    cmd = COMMANDERS[scenario.name](station)
    for port in ("body_targets_rad", "hand_targets_rad"):
        builder.Connect(cmd.targets_source.GetOutputPort(port), layer.GetInputPort(port))

    recorder = None
    # A learned policy renders when it replans; the 10 Hz recorder (a render every 0.1 s, as in data
    # collection) runs only when its frames are kept: the experts read no frames, and an unkept render
    # cost them about a fifth of their wall time (issue 34).
    if camera is not None and config.keep_frames:
        recorder = builder.AddSystem(FrameRecorder(config.camera_period_s, keep=config.keep_frames))
        recorder.set_name("frame_recorder")
        builder.Connect(camera.color_image_output_port(), recorder.get_input_port(0))

    meshcat = lcm = None
    if config.meshcat:
        from pydrake.geometry import MeshcatParams
        from pydrake.lcm import DrakeLcm
        from pydrake.visualization import ApplyVisualizationConfig
        meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))  # loopback only
        # an in-process LCM for the visualizers that publish one: nothing leaves this process
        lcm = DrakeLcm("memq://")
        ApplyVisualizationConfig(config.visualization, builder, plant=plant, scene_graph=scene_graph, meshcat=meshcat,
                                 lcm=lcm)

    export_ports(builder, plant, instance, camera, cmd)
    diagram = builder.Build()
    diagram.set_name(f"g1_{task.name}")
    return World(scenario=scenario, task=task, diagram=diagram, plant=plant, scene_graph=scene_graph, instance=instance,
                 layer=layer, commander=cmd.system, camera=camera, recorder=recorder, state_logger=state_logger,
                 plant_state_logger=plant_state_logger, decoder=cmd.decoder, policy=cmd.policy,
                 action_logger=cmd.action_logger, target_logger=cmd.target_logger, replan_logger=cmd.replan_logger,
                 label_logger=cmd.label_logger, meshcat=meshcat, policy_info=cmd.policy_info,
                 on_plan_logger=cmd.on_plan_logger, plan_target_logger=cmd.plan_target_logger, lcm=lcm)


def initialize(world: World, root_context) -> None:
    """Robot in its standing pose on the ground, objects at the task's seeded initial poses."""
    plant = world.plant
    pc = plant.GetMyMutableContextFromRoot(root_context)
    for name, value in zip(g1.ROBOT_JOINTS, g1.default_joint_positions()):
        plant.GetJointByName(name, world.instance).set_angle(pc, value)
    pelvis = plant.GetBodyByName("pelvis", world.instance)
    if pelvis.is_floating_base_body():
        plant.SetFreeBodyPose(pc, pelvis, RigidTransform(g1.NOMINAL_PELVIS_XYZ))
    world.task.set_initial_state(plant, pc)
