"""The experiment scripts call this package's commands with flags those commands take: a misspelt flag
in a step hours into a resumable script would otherwise fail only when that step is reached."""
import json
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.sh"))
CALL = re.compile(r"-m (rwam_drake(?:\.\w+)+)(.*?)(?=$|;|&&|\|\||\||\s&(?:\s|$))", re.M)
FLAG = re.compile(r"(?<![\w-])(--[a-z][\w-]*)")


def commands(text: str) -> list[tuple[str, list[str]]]:
    """(module, flags) of each ``python -m rwam_drake.X ...`` in a bash script, continuation lines joined
    and the script's arrays (``NAME=(--flag value ...)``, indexed ones included) expanded where they are used.
    An array use it cannot expand is an error: its flags would go unchecked."""
    text = text.replace("\\\n", " ")
    for name, body in re.findall(r"^\s*(?:declare -A\s+)?(\w+)=\((.*?)\)\s*$", text, flags=re.M | re.S):
        body = " ".join(body.split())
        text = re.sub(r'"?\$\{' + name + r'\[[^]]*\]\}"?', lambda _: body, text)
    calls = [(mod, rest) for mod, rest in CALL.findall(text)]
    left = [rest for _, rest in calls if re.search(r"\$\{\w+\[", rest)]
    assert not left, f"an array these checks cannot expand: {left}"
    return [(mod, FLAG.findall(rest)) for mod, rest in calls]


@lru_cache(maxsize=None)
def options_of(module: str) -> frozenset:
    """The option strings of a command's parser, read from the option lines of its --help (not its prose)."""
    out = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True,
                         timeout=180)
    assert out.returncode == 0, f"python -m {module} --help: {out.stderr[-1500:]}"
    heads = [re.split(r"\s{2,}", line.strip())[0] for line in out.stdout.splitlines()
             if re.match(r"\s*--?\w", line)]  # an option line, not a "- " bullet of the description
    return frozenset(f for head in heads for f in FLAG.findall(head))


def test_the_parser_finds_commands_flags_and_expands_arrays():
    text = ('A=(--codec c\n   --vision v)\ndeclare -A V=(\n  [x]="--a2a"\n)\n'
            '$PY -m rwam_drake.evaluate --checkpoint "$B" "${A[@]}" \\\n'
            '    --rollouts 20 --out o && echo done --not-a-flag\n'
            '$PY -m rwam_drake.train ${V[$v]} --out x >> log 2>&1 &\n')
    assert commands(text) == [("rwam_drake.evaluate", ["--checkpoint", "--codec", "--vision", "--rollouts", "--out"]),
                              ("rwam_drake.train", ["--a2a", "--out"])]


def test_known_flags_are_the_parsers_not_words_of_its_description():
    known = options_of("rwam_drake.train")
    assert {"--data", "--out", "--precision", "--no-video"} <= known
    assert "--nproc_per_node" not in known and "--checkpoint" not in known  # named in train's description only


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_flag_a_script_passes_is_one_its_command_takes(script):
    unknown = []
    for module, flags in commands(script.read_text()):
        known = options_of(module)
        unknown += [f"{module} {f}" for f in flags if f not in known]
    assert unknown == [], f"{script.name}: flags its commands do not take: {unknown}"


def _choose_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location("issue36_choose", ROOT / "scripts" / "issue36_choose.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _dev40(run: Path, plate: int, doll: int, bead: int, rollouts: int = 40, seed_set: str = "dev") -> str:
    tasks = {t: {"successes": s, "rollouts": rollouts}
             for t, s in (("plate_stack", plate), ("doll_place", doll), ("bead_pour", bead))}
    (run / "eval_dev40").mkdir(parents=True)
    (run / "eval_dev40" / "results.json").write_text(
        json.dumps({"seed_set": seed_set, "summary": {"rolling": {"tasks": tasks}}}))
    return str(run)


def test_the_final_choice_takes_the_best_40_seed_average_then_plate_stack_then_the_first(tmp_path, capsys):
    choose = _choose_module().main
    b = _dev40(tmp_path / "B", 28, 40, 39)
    more = _dev40(tmp_path / "more", 30, 38, 39)       # same 107 in all, more plates: chosen
    nv0 = _dev40(tmp_path / "nv0", 37, 39, 38)
    nv1 = _dev40(tmp_path / "nv1", 37, 39, 38)         # a full tie: the first given
    assert choose(["--video", b, more, "--novideo", nv0, nv1]) == [more, nv0]
    assert capsys.readouterr().out.split() == [more, nv0]
    better = _dev40(tmp_path / "better", 20, 40, 40)   # 100 < 107: the average comes before plate_stack
    assert choose(["--video", better, b, "--novideo"]) == [b]


def test_the_final_choice_refuses_a_candidate_scored_on_other_seeds(tmp_path):
    choose = _choose_module().main
    b = _dev40(tmp_path / "B", 28, 40, 39)
    short = _dev40(tmp_path / "short", 12, 20, 20, rollouts=20)
    with pytest.raises(SystemExit, match="60 rollouts on seed set .dev."):
        choose(["--video", b, short, "--novideo"])
    with pytest.raises(SystemExit, match="missing"):
        choose(["--video", b, str(tmp_path / "untrained"), "--novideo"])
    test = _dev40(tmp_path / "test", 30, 40, 40, seed_set="test")
    with pytest.raises(SystemExit, match="seed set 'test'"):
        choose(["--video", b, test, "--novideo"])


def _trained_alike(run, other) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", f'PY="{sys.executable}"; source scripts/run_steps.sh; trained_alike "$0" "$1"',
                           str(run), str(other)], cwd=ROOT, capture_output=True, text=True, timeout=60)


def _fake_run(path: Path, losses, data="d1", vision="v1") -> Path:
    path.mkdir(parents=True)
    (path / "train_inputs.json").write_text(json.dumps({"data_sha256": [data], "vision_sha256": vision}))
    (path / "train_log.jsonl").write_text("".join(json.dumps({"step": i, "loss": v}) + "\n"
                                                  for i, v in enumerate(losses)))
    return path


def test_a_baseline_reaches_the_test_seeds_only_trained_alike_and_with_a_falling_finite_loss(tmp_path):
    falling = [1.0 / (1 + i) for i in range(100)]
    run = _fake_run(tmp_path / "run", falling)
    assert _trained_alike(run, _fake_run(tmp_path / "ok", falling)).returncode == 0
    cases = {"other_data": (dict(data="d2"), "data_sha256 differs"),
             "other_vision": (dict(vision="v2"), "vision_sha256 differs")}
    for name, (kw, message) in cases.items():
        out = _trained_alike(run, _fake_run(tmp_path / name, falling, **kw))
        assert out.returncode != 0 and message in out.stderr
    out = _trained_alike(run, _fake_run(tmp_path / "nan", falling[:50] + [float("nan")] + falling[51:]))
    assert out.returncode != 0 and "non-finite: 1" in out.stderr
    out = _trained_alike(run, _fake_run(tmp_path / "flat", [1.0] * 100))
    assert out.returncode != 0 and "not trained" in out.stderr
