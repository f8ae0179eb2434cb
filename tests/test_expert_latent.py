"""The scripted expert acting through the motion-latent codec (the demonstrations' action path)."""
import numpy as np

from rwam_drake import codec as C
from rwam_drake.episode import run_episode
from rwam_drake.world import WorldConfig


def test_expert_latent_emits_78d_actions_on_the_fsq_grid_and_the_decoder_follows_the_expert():
    result, world = run_episode("plate_stack", 0, "expert_latent", duration_s=2.0,
                                config=WorldConfig(camera=False), progress=False)
    ctx = world.extras["context"]
    actions = world.action_logger.FindLog(ctx).data().T
    assert actions.shape[1] == 78 and len(actions) >= 20
    latent = actions[1:, :C.LATENT_SIZE]
    assert np.all(np.abs(latent) <= 1.0)
    np.testing.assert_allclose(C.quantize_latent(latent), latent, atol=1e-6)  # already on the grid
    # the decoded body targets track what the expert itself would command at the end
    expert = world.commander.expert
    xyz, quat, q, _, _ = world.layer.layout.split(
        world.plant.get_state_output_port(world.instance).Eval(world.plant.GetMyContextFromRoot(ctx)))
    want = expert.targets_at(2.0, xyz, quat, expert.q_home)[:29]
    got = world.decoder.GetOutputPort("body_targets_rad").Eval(world.decoder.GetMyContextFromRoot(ctx))
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.05
    assert result.reason == "timeout"  # 2 s of a 26 s plan
