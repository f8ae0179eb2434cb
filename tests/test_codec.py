"""The SONIC-style motion-latent codec and the frame autoencoder (torch only, no simulator)."""
import json

import numpy as np
import pytest
import torch

from rwam_drake import codec as C
from rwam_drake import vision as V
from rwam_drake.g1 import BODY_JOINTS, default_joint_positions
from rwam_drake.robots import urdf_limits
from rwam_drake.expert_motion import random_motion

torch.set_num_threads(1)


def test_fsq_puts_values_on_32_levels_in_unit_interval_with_a_straight_through_gradient():
    x = torch.linspace(-4, 4, 1001, requires_grad=True)
    q = C.fsq(x)
    levels = np.unique(q.detach().numpy().round(6))
    assert len(levels) == 32 and levels.min() == -1.0 and levels.max() == 1.0
    np.testing.assert_allclose(np.diff(levels), 2 / 31, atol=1e-5)
    q.sum().backward()
    np.testing.assert_allclose(x.grad.numpy(), (1 - torch.tanh(x.detach()) ** 2).numpy(), rtol=1e-4, atol=1e-6)
    z = np.random.default_rng(0).normal(size=(3, 64))
    g = C.quantize_latent(z)
    assert np.array_equal(C.quantize_latent(g), g) and np.abs(g).max() <= 1.0


def test_shipped_codec_reconstructs_a_held_out_expert_motion_within_2_centiradians():
    from rwam_drake.expert_motion import expert_motion
    codec, _ = C.load_codec()
    motion = expert_motion("doll_place", 100)  # a seed the codec was not trained on
    out = C.decode_sequence(codec, motion)
    rms = float(np.sqrt(np.mean((out - motion[1:1 + len(out)]) ** 2)))
    assert rms <= 0.02, rms


def test_codec_latent_is_on_the_fsq_grid_and_bad_shapes_are_named():
    codec, _ = C.load_codec()
    d = default_joint_positions()[:29]
    z = codec.encode(np.tile(d, (5, 1)), d)
    assert z.shape == (64,) and np.abs(z).max() <= 1.0
    assert np.array_equal(C.quantize_latent(z), z)  # already on the FSQ grid
    with pytest.raises(ValueError, match="shape"):
        codec.encode(np.zeros((4, 29)), d)


def test_closed_loop_reconstruction_of_an_unseen_smooth_motion_is_within_2_centiradians():
    codec, _ = C.load_codec()
    lim = urdf_limits()
    lower = np.array([lim[n]["lower"] for n in BODY_JOINTS])
    upper = np.array([lim[n]["upper"] for n in BODY_JOINTS])
    motion = random_motion(np.random.default_rng(424242), lower, upper, default_joint_positions()[:29], seconds=4.0)
    out = C.decode_sequence(codec, motion)
    rms = float(np.sqrt(np.mean((out - motion[1:1 + len(out)]) ** 2)))
    assert rms <= 0.02, rms


def test_codec_save_load_roundtrip_is_bitwise_and_bad_checkpoints_name_the_problem(tmp_path):
    codec, _ = C.load_codec()
    C.save_codec(tmp_path / "c", codec, {"note": "copy"})
    again, extra = C.load_codec(tmp_path / "c")
    assert extra == {"note": "copy"}
    for (k, a), b in zip(codec.state_dict().items(), again.state_dict().values()):
        assert torch.equal(a, b), k
    with pytest.raises(FileNotFoundError, match="nothing.config.json"):
        C.load_codec(tmp_path / "nothing")
    meta = json.loads((tmp_path / "c" / "config.json").read_text())
    meta["config"]["hidden_size"] = 3
    (tmp_path / "c" / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="hidden_size"):
        C.load_codec(tmp_path / "c")


def test_frame_autoencoder_reconstructs_a_head_camera_frame_above_15_db():
    from rwam_drake.world import build_world, initialize
    from worlds import scenario
    world = build_world(scenario("plate_stack", 7, camera=True))  # a layout it was not trained on
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    rgb = np.array(world.camera.color_image_output_port().Eval(world.camera.GetMyContextFromRoot(ctx)).data[:, :, :3])
    model, _ = V.load_vision()
    rec = model.decode(model.encode(rgb)).astype(np.float64)
    psnr = 10 * np.log10(255.0 ** 2 / np.mean((rec - rgb) ** 2))
    assert psnr > 15, psnr


def test_frame_autoencoder_latent_shape_dtype_and_bad_images():
    model, _ = V.load_vision()
    img = np.zeros((224, 320, 3), np.uint8)
    img[100:, :] = (150, 100, 60)
    z = model.encode(img)
    assert z.shape == (16, 16) and z.dtype == np.float32 and np.all(np.isfinite(z))
    back = model.decode(z)
    assert back.shape == (224, 320, 3) and back.dtype == np.uint8
    with pytest.raises(ValueError, match="uint8"):
        model.encode(img.astype(np.float32))
    with pytest.raises(ValueError, match="224, 320"):
        model.encode(np.zeros((112, 160, 3), np.uint8))


def test_frozen_parts_train_on_training_seeds_and_refuse_evaluation_seeds(capsys):
    from rwam_drake.cli import seeds_text, training_seeds
    from rwam_drake.tools import train_codec, train_vision
    assert training_seeds("1000-1002,2000") == [1000, 1001, 1002, 2000] and seeds_text([1000, 1001, 1002, 2000]) == "1000-1002,2000"
    for main, argv in ((train_codec.main, ["--train-seeds", "0-9"]), (train_codec.main, ["--test-seeds", "99-101"]),
                       (train_vision.main, ["--seeds", "0-5"])):
        with pytest.raises(SystemExit) as e:
            main(argv + ["--out", "unused"])
        assert e.value.code == 2 and "evaluation seeds" in capsys.readouterr().err


def test_the_frame_encoder_trains_on_demonstrations_holding_out_whole_episodes_and_records_their_seeds(tmp_path):
    import json
    from rwam_drake import collect
    from rwam_drake.tools import train_vision
    from rwam_drake.vision import load_vision
    demos = tmp_path / "demos"
    assert collect.main(["--tasks", "doll_place", "--episodes", "2", "--duration", "0.3", "--keep-failed",
                         "--no-progress", "--out", str(demos)]) == 0
    out = tmp_path / "vision"
    assert train_vision.main(["--data", str(demos), "--holdout", "2", "--stride", "1", "--steps", "2", "--out", str(out)]) == 0
    extra = json.loads((out / "config.json").read_text())["extra"]
    assert (extra["seeds"], extra["heldout_seeds"]) == ("1000", "1001")  # the second episode of the task is held out
    assert extra["frames"] == 2 * 3 and np.isfinite(extra["heldout_psnr_db"])  # 0.3 s: decisions at 0, 0.1, 0.2 s
    model, _ = load_vision(out)
    assert model.encode(np.zeros((224, 320, 3), np.uint8)).shape == (16, 16)


def test_the_frozen_part_trainers_ask_where_to_write_and_never_default_into_the_shipped_weights(capsys):
    from rwam_drake.tools import train_codec, train_vision
    for main in (train_codec.main, train_vision.main):
        with pytest.raises(SystemExit) as e:
            main([])
        assert e.value.code == 2 and "--out" in capsys.readouterr().err
