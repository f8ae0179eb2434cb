"""The scripted expert acting through the motion-latent codec (the demonstrations' action path)."""
import numpy as np

from rwam_drake import codec as C
from rwam_drake import g1
from rwam_drake.episode import action_log, run_episode
from worlds import scenario


def test_expert_latent_emits_78d_actions_on_the_fsq_grid_and_the_decoder_follows_the_expert():
    ep = run_episode(scenario(commander="expert_latent"), 2.0, progress=False)
    result, world, ctx = ep.result, ep.world, ep.context
    actions = action_log(world, ctx)
    assert actions.shape[1] == g1.ACTION_SIZE and len(actions) >= 20
    latent = actions[1:, g1.ACTION_LATENT]
    assert np.all(np.abs(latent) <= 1.0)
    np.testing.assert_allclose(C.quantize_latent(latent), latent, atol=1e-6)  # already on the grid
    # the decoded body targets track what the expert itself would command at the end
    planner = world.commander.planner
    xyz, quat, q, _, _ = world.layer.layout.split(
        world.plant.get_state_output_port(world.instance).Eval(world.plant.GetMyContextFromRoot(ctx)))
    want = planner.targets_at(2.0, xyz, quat, planner.solve_knots(g1.NOMINAL_PELVIS_XYZ, g1.NOMINAL_PELVIS_QUAT_WXYZ))[g1.BODY]
    got = world.decoder.GetOutputPort("body_targets_rad").Eval(world.decoder.GetMyContextFromRoot(ctx))
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.05
    assert result.reason == "timeout"  # 2 s of a 26 s plan
