"""The frozen parts (motion codec, frame autoencoder) may learn from training seeds (1000 and up) only: every
seed a part records having seen, trained on or held out, lies outside the evaluation seeds 0-99."""
import json
from pathlib import Path

import pytest

from rwam_drake.cli import parse_seeds

ROOT = Path(__file__).resolve().parents[1]
SEED_FIELDS = ("train_seeds", "test_seeds", "seeds", "heldout_seeds")
EVALUATION_SEEDS = set(range(100))


def seen_seeds(config: dict) -> set[int]:
    extra = config.get("extra", {})
    return {s for f in SEED_FIELDS if f in extra for s in parse_seeds(str(extra[f]))}


@pytest.mark.parametrize("record", ["codec_config.json", "vision_config.json"])
def test_the_rebuilt_frozen_parts_saw_no_evaluation_seed(record):
    """The parts issue 36 rebuilt to ship (docs/results/issue36_frozen_parts); weights/ joins when they ship."""
    config = json.loads((ROOT / "docs/results/issue36_frozen_parts" / record).read_text())
    seen = seen_seeds(config)
    assert seen and min(seen) >= 1000 and not seen & EVALUATION_SEEDS


def test_an_overlap_with_the_evaluation_seeds_is_found():
    assert seen_seeds({"extra": {"train_seeds": "0-9", "test_seeds": "100-102"}}) & EVALUATION_SEEDS == set(range(10))
    assert not seen_seeds({"extra": {"seeds": "1000-1003,1005"}}) & EVALUATION_SEEDS
