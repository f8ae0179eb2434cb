"""One function builds the diagram for a task: G1 + scene in a MultibodyPlant (SAP, 2 ms), the
whole-body layer, the commander (scripted expert for now), the head camera and its recorder."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, DiscreteContactApproximation, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from rwam_drake import robots
from rwam_drake.systems.camera import FrameRecorder, add_head_camera
from rwam_drake.systems.expert import ScriptedExpert
from rwam_drake.systems.whole_body import WholeBodyLayer
from rwam_drake.tasks import make_task
from rwam_drake.tasks.base import RobotSummary, Task

PELVIS_HEIGHT_M = 0.757  # feet flat on the ground in the default pose


@dataclass
class WorldConfig:
    time_step_s: float = 0.002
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

    def robot_summary(self, root_context) -> RobotSummary:
        pc = self.plant.GetMyContextFromRoot(root_context)
        X = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("torso_link", self.instance))
        Xp = self.plant.EvalBodyPoseInWorld(pc, self.plant.GetBodyByName("pelvis", self.instance))
        tilt = float(np.arccos(np.clip(X.rotation().matrix()[2, 2], -1.0, 1.0)))
        return RobotSummary(Xp.translation().copy(), tilt)

    def object_poses(self, root_context) -> dict[str, np.ndarray]:
        return self.task.object_poses(self.plant, self.plant.GetMyContextFromRoot(root_context))


def build_world(task: str | Task, seed: int = 0, config: WorldConfig | None = None, policy: str = "expert",
                plan=None) -> World:
    """The diagram for ``task`` with seed ``seed``. ``plan`` overrides the expert's plan (tests)."""
    config = config or WorldConfig()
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

    if policy != "expert":
        raise KeyError(f"unknown policy {policy!r}; valid policies: expert")
    plan = task.make_expert_plan(task.initial_object_poses()) if plan is None else plan
    commander = builder.AddSystem(ScriptedExpert(plant, instance, plan))
    commander.set_name("scripted_expert")
    builder.Connect(plant.get_state_output_port(instance), commander.GetInputPort("robot_state"))
    builder.Connect(commander.GetOutputPort("body_targets_rad"), layer.GetInputPort("body_targets_rad"))
    builder.Connect(commander.GetOutputPort("hand_targets_rad"), layer.GetInputPort("hand_targets_rad"))

    recorder = None
    if config.camera:
        camera = add_head_camera(builder, plant, scene_graph, instance)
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
    return World(task, diagram, plant, scene_graph, instance, layer, commander, recorder, meshcat)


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
