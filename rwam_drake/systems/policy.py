"""``RollingWamPolicy``: the Drake adapter of the policy runtime (``rwam_drake.policy.WamPolicy``).

It declares the ports, keeps the runtime's whole ``PolicyState`` packed in one discrete state vector of
its Context, and calls the runtime's pure ``step`` every tick (0.1 s, or 20 ms with latency): one
diagram, many contexts.

Input ports
  ``camera_image`` (abstract ``ImageRgba8U``, 320 x 224): the head camera (rendered only when the
      policy replans);
  ``robot_state``: the G1 instance state of the plant; the policy uses the 43 joint positions;
  ``body_command_rad`` (29): the decoder's body targets (read by a model trained with them,
      ``train --command-state``, at every replan, and by a ``joint_targets`` model at every tick, to encode
      its next target; ``rwam_drake.world`` connects it from the decoder).
Output ports
  ``action`` (78): [64 motion latent | 7 left hand | 7 right hand], the current command;
  ``action_stamp`` (1): incremented with every newly emitted action (0 before the first);
  ``replan`` (4): the last sampler cycle [cycles run, time s, compute ms, applied latency ms]; a logger
      on it recovers every cycle (``replan_records``);
  ``window_noise_levels`` (W): the noise level of every chunk of the held window now;
  ``cycle_noise_levels`` (2 W): the levels at the start and at the end of the last cycle;
  ``predicted_video_latents`` (C * 16 * 16): the last cycle's predicted clean future video latents
      (C = W for rolling, 1 for joint, 0 for fast);
  ``observation_latent`` (16 * 16): the frame encoder's latent of the last observed image.
Discrete state
  ``policy_state``: ``WamPolicy.pack_state`` (``WamPolicy.state_slices`` names its parts).
"""
from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from rwam_drake import g1, robots
from rwam_drake.policy import COMMAND_KEY, IMAGE_KEY, STATE_KEY, ReplanRecord, WamPolicy  # noqa: E402  (torch, after pydrake)


class RollingWamPolicy(LeafSystem):
    def __init__(self, plant, instance, runtime: WamPolicy):
        super().__init__()
        self.runtime = runtime
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        self.DeclareAbstractInputPort("camera_image", Value(ImageRgba8U(g1.IMAGE_WIDTH, g1.IMAGE_HEIGHT)))
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        self.DeclareVectorInputPort("body_command_rad", g1.NUM_BODY)
        self._s = self.DeclareDiscreteState(runtime.pack_state(runtime.initial_state()))
        self.DeclarePeriodicDiscreteUpdateEvent(runtime.tick_s, 0.0, self._update)

        sl = runtime.state_slices()

        def out(*names):
            idx = np.concatenate([np.arange(sl[n].start, sl[n].stop) for n in names])
            return lambda c, o: o.SetFromVector(c.get_discrete_state(self._s).value()[idx])

        def declare(name, *fields):
            size = sum(sl[f].stop - sl[f].start for f in fields)
            if size:
                self.DeclareVectorOutputPort(name, size, out(*fields), {self.xd_ticket()})
            else:  # Fast-WAM predicts no video: a zero-size port keeps the interface the same
                self.DeclareVectorOutputPort(name, 0, lambda c, o: None, {self.xd_ticket()})

        cycles = slice(sl["sampler"].start, sl["sampler"].start + 1)  # the packed sampler state starts with it
        sl["cycles"] = cycles
        declare("action", "action")
        declare("action_stamp", "stamp")
        declare("replan", "cycles", "replan_t_s", "replan_compute_ms", "replan_latency_ms")
        declare("window_noise_levels", "sigma_window")
        declare("cycle_noise_levels", "sigma_before", "sigma_after")
        declare("predicted_video_latents", "predicted_video")
        declare("observation_latent", "observation_latent")

    # ------------------------------------------------------------------ context access
    def get_policy_state(self, context):
        """The runtime's ``PolicyState`` held in ``context`` (this system's own context)."""
        return self.runtime.unpack_state(context.get_discrete_state(self._s).value())

    def set_policy_state(self, context, state) -> None:
        context.get_mutable_discrete_state(self._s).set_value(self.runtime.pack_state(state))

    # ------------------------------------------------------------------ inputs
    def observe(self, context) -> dict:
        """The runtime's observation from the input ports (the checks name the port)."""
        img = self.get_input_port(0).Eval(context)
        if not isinstance(img, ImageRgba8U):
            raise ValueError(f"RollingWamPolicy: input port 'camera_image' must carry an ImageRgba8U, got {type(img).__name__}")
        if (img.width(), img.height()) != (g1.IMAGE_WIDTH, g1.IMAGE_HEIGHT):
            raise ValueError(f"RollingWamPolicy: input port 'camera_image' must be {g1.IMAGE_WIDTH}x{g1.IMAGE_HEIGHT} "
                             f"(width x height), got {img.width()}x{img.height()}")
        x = np.asarray(self.get_input_port(1).Eval(context), float)
        if not np.all(np.isfinite(x)):
            bad = np.flatnonzero(~np.isfinite(x))[:5].tolist()
            raise ValueError(f"RollingWamPolicy: input port 'robot_state' holds NaN/inf (entries {bad})")
        _, _, q, _, _ = self.layout.split(x)
        obs = {IMAGE_KEY: np.asarray(img.data)[:, :, :3], STATE_KEY: q}
        if self.runtime.observes_command:
            port = self.GetInputPort("body_command_rad")
            if not port.HasValue(context):
                raise ValueError("RollingWamPolicy: the model observes the decoder command: connect input port "
                                 "'body_command_rad' (the SonicDecoder's 'body_targets_rad')")
            obs[COMMAND_KEY] = np.asarray(port.Eval(context), float)
        return obs

    def _update(self, context, discrete_state):
        s = self.get_policy_state(context)
        command = None
        if self.runtime.encodes_targets:  # read every tick (cheap), unlike the camera
            port = self.GetInputPort("body_command_rad")
            if not port.HasValue(context):
                raise ValueError("RollingWamPolicy: a joint_targets model encodes its targets against the decoder "
                                 "command: connect input port 'body_command_rad' (the SonicDecoder's 'body_targets_rad')")
            command = np.asarray(port.Eval(context), float)
        s = self.runtime.step(s, context.get_time(), lambda: self.observe(context), command=command)
        discrete_state.get_mutable_vector(self._s).set_value(self.runtime.pack_state(s))


def replan_records(runtime: WamPolicy, log_data: np.ndarray, last_state=None) -> list[ReplanRecord]:
    """Every sampler cycle, from a log of the ``replan`` port (4 x samples, sampled at least once per
    chunk): one record per new cycle count. ``last_state`` (the policy's ``PolicyState`` now) adds a
    cycle run after the log's last sample."""
    out, seen = [], 0
    for cycles, t, compute_ms, latency_ms in np.asarray(log_data).T:
        if int(cycles) > seen:
            seen = int(cycles)
            out.append(ReplanRecord(float(t), seen - 1, runtime.cycle_mode(seen - 1), float(compute_ms), float(latency_ms)))
    if last_state is not None and last_state.cycle > seen:
        out.append(runtime.replan_record(last_state))
    return out


__all__ = ["RollingWamPolicy", "replan_records"]
