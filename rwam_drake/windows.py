"""Training windows from a demonstration dataset (Drake-free): what one Rolling-WAM training sample holds.

A sample starts at frame k of an episode: the observation is frame k's latent (the frozen frame encoder),
the robot state and the instruction; the window holds W chunks of K actions, chunk j = actions
k + jK .. k + (j+1)K - 1, and chunk j's future video is the latent of the frame at its end, k + (j+1)K.
Past an episode's last frame the robot holds still: the last action and the last frame repeat.
Actions and states are standardized with the dataset's statistics (``Normalization``, saved with the
weights, applied again by the policy at run time). ``smooth_actions = n > 1`` replaces the motion-latent
part of the action labels by its centred n-frame moving average within each episode: the codec's
quantized latents dither between neighbouring levels from one decision to the next (a quarter of their
variance), which no observation predicts; their local average drives the decoder as well (replays of
3- and 5-frame averages succeed) and is what a policy can learn. In a perturbed (DART) episode the
recorded labels are corrections back onto the plan at every step; a chunk is executed open loop, so its
labels are the correction at its first step followed by the expert's on-plan actions (``chunk_labels``).
Frame latents are computed once per dataset and frame encoder and cached (``.cache/latents``).
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from rwam_drake import dataset
from rwam_drake.io import atomic_save_npy, cache_root
from rwam_drake.wam.text import tokenize


@dataclass(frozen=True)
class Normalization:
    """x_normalized = (x - mean) / std, per dimension (std floored so constant dimensions stay finite)."""
    action_mean: tuple
    action_std: tuple
    state_mean: tuple
    state_std: tuple

    @classmethod
    def fit(cls, actions: np.ndarray, states: np.ndarray, min_std: float = 1e-2) -> "Normalization":
        t = lambda x: tuple(float(v) for v in x)  # noqa: E731
        return cls(t(actions.mean(0)), t(np.maximum(actions.std(0), min_std)),
                   t(states.mean(0)), t(np.maximum(states.std(0), min_std)))

    @classmethod
    def identity(cls, action_dim: int, state_dim: int) -> "Normalization":
        return cls((0.0,) * action_dim, (1.0,) * action_dim, (0.0,) * state_dim, (1.0,) * state_dim)

    def to_dict(self) -> dict:
        return {k: list(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict, source: str = "checkpoint") -> "Normalization":
        try:
            return cls(**{k: tuple(float(x) for x in d[k]) for k in ("action_mean", "action_std", "state_mean", "state_std")})
        except (KeyError, TypeError) as e:
            raise ValueError(f"{source}: normalization needs action_mean, action_std, state_mean, state_std ({e})") from None

    def actions(self, a):
        return (np.asarray(a, np.float32) - np.float32(self.action_mean)) / np.float32(self.action_std)

    def actions_back(self, a):
        return np.asarray(a, np.float32) * np.float32(self.action_std) + np.float32(self.action_mean)

    def state(self, s):
        return (np.asarray(s, np.float32) - np.float32(self.state_mean)) / np.float32(self.state_std)


def smooth_latents(actions: np.ndarray, n: int) -> np.ndarray:
    """(T, A) actions with the motion-latent columns replaced by their centred n-frame moving average
    (the episode's ends repeated); hand commands untouched. n = 1: unchanged."""
    from rwam_drake import g1
    n = int(n)
    if n < 1 or n % 2 == 0:
        raise ValueError(f"smooth_actions must be an odd integer >= 1, got {n}")
    if n == 1:
        return actions
    lat = actions[:, g1.ACTION_LATENT]
    pad = np.pad(lat, ((n // 2, n // 2), (0, 0)), mode="edge")
    out = actions.copy()
    out[:, g1.ACTION_LATENT] = np.mean([pad[i:i + len(lat)] for i in range(n)], axis=0)
    return out


def target_labels(episode: dataset.EpisodeData) -> np.ndarray:
    """(T, 43) ``joint_targets`` labels of an episode: at frame t, the decoder's body command recorded at
    frame t + 1 (where frame t's latent took it, 0.1 s later; the last frame's repeats) and frame t's 14
    hand commands. Unlike the latent, these are absolute, so where an object lies shows up in them directly
    (the encoder re-derives the latent, closed loop); they carry the codec's reconstruction error (2-5 mrad
    on the legs). An episode that records the true plan's targets (``plan_targets``: perturbed, where its
    commands carry the perturbation, or ``collect --plan-labels``) is labelled with those."""
    from rwam_drake import g1
    if episode.plan_targets is not None:
        return np.asarray(episode.plan_targets, np.float32)
    if episode.commands is None:
        raise ValueError(f"episode {episode.episode_index} lacks the {dataset.COMMAND_KEY!r} feature that "
                         f"joint_targets labels are made of; record it with the current collect")
    cmd = np.asarray(episode.commands, np.float32)
    nxt = cmd[np.minimum(np.arange(len(cmd)) + 1, len(cmd) - 1)]
    return np.concatenate([nxt, np.asarray(episode.actions, np.float32)[:, g1.ACTION_HANDS]], axis=1)


def chunk_labels(labels: np.ndarray, on_plan: np.ndarray | None, start: int, length: int) -> np.ndarray:
    """The (length, A) action labels from frame ``start``: the expert's action there, then its on-plan
    actions (``on_plan`` None, as in unperturbed episodes: the recorded labels throughout). Past the
    episode's end the last frame's action repeats (the robot holds still)."""
    steps = np.minimum(start + np.arange(length), len(labels) - 1)
    if on_plan is None:
        return labels[steps]
    out = on_plan[steps]  # a copy (fancy indexing)
    out[0] = labels[steps[0]]
    return out


def dataset_digest(root) -> str:
    """SHA-256 over the dataset's data, videos and LeRobot tables (not this project's collection log)."""
    root, h = Path(root), hashlib.sha256()
    for p in sorted(list((root / "data").rglob("*.parquet")) + list((root / "videos").rglob("*.mp4"))
                    + [root / "meta/info.json", root / "meta/tasks.parquet"] + sorted((root / "meta/episodes").rglob("*.parquet"))):
        h.update(str(p.relative_to(root)).encode() + p.read_bytes())
    return h.hexdigest()


def _encoding_code_key() -> str:
    """The frame encoder's and the video reader's code and PyAV's version: latents another of these made
    (a changed layer, another decoder) are encoded again, not reused."""
    import av
    from rwam_drake import video, vision
    h = hashlib.sha256(av.__version__.encode())
    for module in (vision, video):
        h.update(Path(module.__file__).read_bytes())
    return h.hexdigest()


def frame_latents(root, episodes: list[dataset.EpisodeData], vision, vision_key: str, progress: bool = True) -> list[np.ndarray]:
    """(N, Tv, Dv) frame-encoder latents of every episode's frames, cached per dataset and encoder."""
    from rwam_drake.io import progress_bar
    cache = cache_root() / "latents" / f"{dataset_digest(root)[:16]}_{vision_key[:16]}_{_encoding_code_key()[:12]}"
    out = []
    for ep in progress_bar(progress, episodes, desc="encode frames", unit="episode", leave=False):
        path = cache / f"episode_{ep.episode_index:06d}.npy"
        if path.exists():
            out.append(np.load(path))
            continue
        frames = ep.read_frames()
        with torch.inference_mode():
            lat = np.concatenate([vision.encode(frames[i:i + 64]) for i in range(0, len(frames), 64)])
        atomic_save_npy(path, lat.astype(np.float32))
        out.append(lat.astype(np.float32))
    return out


class WindowData:
    """All training samples of a dataset; ``batch(indices)`` assembles them as the loss expects."""

    def __init__(self, episodes: list[dataset.EpisodeData], latents: list[np.ndarray], chunk_len: int, window: int,
                 text_vocab: int, text_len: int, norm: Normalization | None = None, smooth_actions: int = 1,
                 command_state: bool = False, action_space: str = "latent"):
        if not episodes:
            raise ValueError("the dataset holds no episodes")
        from rwam_drake import g1
        g1.action_size(action_space)  # checks the name
        if action_space == "joint_targets" and smooth_actions != 1:
            raise ValueError(f"smooth_actions={smooth_actions}: joint_targets labels carry no quantization dither "
                             f"to average away; use 1")
        perturbed = [e.episode_index for e in episodes
                     if e.on_plan_actions is not None and e.plan_targets is None]
        if action_space == "joint_targets" and perturbed:
            raise ValueError(f"joint_targets: {len(perturbed)} perturbed (collect --perturb) episodes (indices "
                             f"{perturbed[:5]}...) record no {dataset.PLAN_TARGETS_KEY!r}: their recorded commands "
                             f"include the injected motion, so they are no targets; recollect them with the current "
                             f"collect, or train joint_targets on clean collections")
        if command_state:
            missing = [e.episode_index for e in episodes if e.commands is None]
            if missing:
                raise ValueError(f"command_state: {len(missing)} episodes (indices {missing[:5]}...) lack the "
                                 f"{dataset.COMMAND_KEY!r} feature; record them with the current collect")
        states = [g1.policy_state(e.states, e.commands if command_state else None) for e in episodes]
        self.K, self.W = int(chunk_len), int(window)
        labels = ([np.asarray(e.actions, np.float32) for e in episodes] if action_space == "latent"
                  else [target_labels(e) for e in episodes])
        self.norm = norm or Normalization.fit(np.concatenate(labels), np.concatenate(states))
        self.actions = [smooth_latents(self.norm.actions(a), smooth_actions) for a in labels]
        # on-plan labels exist as latents only (DART episodes); joint_targets train on the recorded commands
        self.on_plan = [smooth_latents(self.norm.actions(e.on_plan_actions), smooth_actions)
                        if e.on_plan_actions is not None and action_space == "latent" else None
                        for e in episodes]
        self.states = [self.norm.state(s) for s in states]
        self.latents = latents
        self.text = [tokenize(e.instruction, text_vocab, text_len) for e in episodes]
        lengths = np.array([len(a) for a in self.actions])
        self.episode_of = np.repeat(np.arange(len(episodes)), lengths)
        self.frame_of = np.concatenate([np.arange(n) for n in lengths])
        self.task_of = [str(e.meta.get("task_name", e.instruction)) for e in episodes]

    def __len__(self) -> int:
        return len(self.episode_of)

    def frames_per_task(self) -> dict[str, int]:
        """{task: training frames}, in the order the tasks first appear."""
        out: dict[str, int] = {}
        for e, task in enumerate(self.task_of):
            out[task] = out.get(task, 0) + len(self.actions[e])
        return out

    def draw(self, n: int, generator):
        """``n`` sample indices from ``generator``, uniform over frames."""
        return torch.randint(len(self), (n,), generator=generator)

    def sample(self, i: int) -> dict:
        e, k = int(self.episode_of[i]), int(self.frame_of[i])
        acts, lat = self.actions[e], self.latents[e]
        n = len(acts)
        ends = np.minimum(k + (np.arange(self.W) + 1) * self.K, n - 1)
        actions = chunk_labels(acts, self.on_plan[e], k, self.W * self.K)
        out = {"obs_latent": lat[k], "text_ids": self.text[e], "state": self.states[e][k],
               "video": lat[ends], "actions": actions.reshape(self.W, self.K, -1)}
        return out

    def batch(self, indices, window: int | None = None) -> dict[str, torch.Tensor]:
        """The samples at ``indices``; ``window`` keeps their first W chunks (a W-chunk sample, for
        training with W drawn per batch; at most the data's W)."""
        if window is not None and not 1 <= window <= self.W:
            raise ValueError(f"batch: window must lie in 1..{self.W} (the data's W), got {window}")
        items = [self.sample(int(i)) for i in indices]
        out = {k: torch.from_numpy(np.stack([it[k] for it in items])) for k in items[0]}
        if window is not None:
            out["video"], out["actions"] = out["video"][:, :window], out["actions"][:, :window]
        return out
