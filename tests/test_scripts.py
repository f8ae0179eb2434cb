"""The experiment scripts call this package's commands with flags those commands take: a misspelt flag
in a step hours into a resumable script would otherwise fail only when that step is reached."""
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.sh"))
CALL = re.compile(r"-m (rwam_drake(?:\.\w+)+)(.*?)(?=$|;|&&|\|\||\|)", re.M)


def commands(text: str) -> list[tuple[str, list[str]]]:
    """(module, flags) of each ``python -m rwam_drake.X ...`` in a bash script, continuation lines joined
    and the script's one-line arrays (``NAME=(--flag value ...)``) expanded where they are used."""
    text = text.replace("\\\n", " ")
    for name, body in re.findall(r"^\s*(\w+)=\((.*)\)", text, flags=re.M):
        text = text.replace(f'"${{{name}[@]}}"', body).replace(f"${{{name}[@]}}", body)
    return [(mod, re.findall(r"(?<![\w-])(--[a-z][\w-]*)", rest)) for mod, rest in CALL.findall(text)]


@lru_cache(maxsize=None)
def options_of(module: str) -> str:
    out = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True,
                         timeout=180)
    assert out.returncode == 0, f"python -m {module} --help: {out.stderr[-1500:]}"
    return out.stdout


def test_the_parser_finds_commands_flags_and_expands_arrays():
    text = ('A=(--codec c --vision v)\n$PY -m rwam_drake.evaluate --checkpoint "$B" "${A[@]}" \\\n'
            '    --rollouts 20 --out o && echo done --not-a-flag\n')
    assert commands(text) == [("rwam_drake.evaluate", ["--checkpoint", "--codec", "--vision", "--rollouts", "--out"])]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_flag_a_script_passes_is_one_its_command_takes(script):
    unknown = []
    for module, flags in commands(script.read_text()):
        known = set(re.findall(r"(?<![\w-])(--[a-z][\w-]*)", options_of(module)))
        unknown += [f"{module} {f}" for f in flags if f not in known]
    assert unknown == [], f"{script.name}: flags its commands do not take: {unknown}"
