"""File writing and the shipped-weights directory: one home for both.

Every file the package writes (results, checkpoints, caches, videos, meshes) goes through
``atomic_write``: the content lands in a temporary file beside the target and replaces it in one
``os.replace``, so a reader never sees a partial file and an interrupted write leaves the old one.
"""
from __future__ import annotations

import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Callable

REPO_ROOT = Path(__file__).resolve().parents[1]
_UMASK = os.umask(0)
os.umask(_UMASK)
WEIGHTS_ROOT = REPO_ROOT / "weights"


def weights_dir(name: str) -> Path:
    """A shipped weights directory, e.g. ``weights_dir("codec")`` -> ``<repo>/weights/codec``."""
    return WEIGHTS_ROOT / name


def checkpoint_method(directory) -> str | None:
    """The method (rolling, joint, fast) a checkpoint directory's config.json was trained for, or None
    when it has no config.json."""
    cfg = Path(directory) / "config.json"
    if not cfg.is_file():
        return None
    try:
        return json.loads(cfg.read_text())["config"].get("method", "rolling")
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError) as e:
        raise ValueError(f"{cfg}: not a checkpoint config (expected JSON with a 'config' object: {e})") from None


def shipped_policy() -> tuple[str, str] | None:
    """(method, directory) of the trained policy shipped in ``weights/policy``, or None when none is shipped."""
    shipped = weights_dir("policy")
    method = checkpoint_method(shipped)
    return None if method is None else (method, str(shipped))


def shipped_checkpoint_for(method: str, hint: str = "give a checkpoint") -> str:
    """The shipped weights/policy directory when it was trained for ``method``; a ValueError naming what is
    shipped otherwise."""
    shipped = shipped_policy()
    if shipped is None or shipped[0] != method:
        have = f"the shipped policy is {shipped[0]}" if shipped else "no trained policy is shipped in weights/policy"
        raise ValueError(f"no checkpoint for {method}: {hint} ({have})")
    return shipped[1]


def cache_root() -> Path:
    """Where rebuildable caches live (``$RWAM_CACHE`` or ``<repo>/.cache``)."""
    return Path(os.environ.get("RWAM_CACHE", REPO_ROOT / ".cache"))


def atomic_write(path, write: Callable[[str], None], suffix: str = ".tmp") -> Path:
    """Create ``path`` atomically: ``write(tmp_path)`` fills a temporary file in the same folder, which
    then replaces ``path``. ``suffix`` is the temporary file's extension (writers that choose their
    format from it, like OpenCV's, need the real one). The folder is created if missing."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the permissions open() would
        os.replace(tmp, path)
    except OSError as e:  # a full disk, a read-only folder: the old file stays, and the error names the path
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise OSError(e.errno, f"could not write {path}: {e.strerror or e}") from e
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def check_writable(path, what: str = "output") -> Path:
    """Refuse, before any work, an output path whose folder cannot be created or written (ValueError)."""
    folder = Path(path).parent if Path(path).suffix else Path(path)
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {path}: {probe} is not writable")
    return Path(path)


def atomic_write_text(path, text: str) -> Path:
    def write(tmp):
        with open(tmp, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
    return atomic_write(path, write)


def atomic_write_json(path, data, **dump_kwargs) -> Path:
    dump_kwargs.setdefault("indent", 2)
    return atomic_write_text(path, json.dumps(data, **dump_kwargs) + "\n")


def write_report(out, stem: str, summary: dict, markdown: str, plot: Callable[[dict, Path], bool],
                 tool: str) -> None:
    """Write a summary tool's outputs, ``out/{stem}.json``, ``.md`` and ``.png`` (``plot`` returns False
    where there is nothing to draw or no matplotlib), and print the table and what was written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / f"{stem}.json", summary)
    atomic_write_text(out / f"{stem}.md", markdown)
    plotted = plot(summary, out / f"{stem}.png")
    print(markdown, flush=True)
    print(f"[{tool}] wrote {out}/{stem}.json, {stem}.md{f', {stem}.png' if plotted else ''}")


def atomic_save_npy(path, array) -> Path:
    import numpy as np
    def write(tmp):
        with open(tmp, "wb") as f:
            np.save(f, array)
    return atomic_write(path, write, suffix=".npy")


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend, or None where matplotlib is missing (plots are
    an extra: the commands that draw them still write their JSON)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def save_figure(fig, path, dpi: int = 110) -> Path:
    """Write a matplotlib figure as a PNG atomically and release it."""
    import matplotlib.pyplot as plt
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi), suffix=".png")
    finally:
        plt.close(fig)


def progress_bar(enabled: bool = True, iterable=None, **tqdm_kwargs):
    """A tqdm bar on stderr that shows itself only when stderr is a terminal (a log file gets no
    carriage-return updates); ``enabled=False`` turns it off everywhere."""
    from tqdm import tqdm
    return tqdm(iterable, disable=None if enabled else True, **tqdm_kwargs)


def load_typed_yaml(schema, text: str, source: str, defaults=None):
    """``schema`` from YAML through Drake's ``yaml_load_typed`` (fields it leaves out from ``defaults``, where
    given): unknown fields, wrong types and bad YAML become one ValueError naming ``source``."""
    from pydrake.common.yaml import yaml_load_typed
    from yaml import YAMLError  # the parser pydrake's loader uses
    try:
        if defaults is not None:
            return yaml_load_typed(schema=schema, data=text, defaults=defaults)
        return yaml_load_typed(schema=schema, data=text)
    except (RuntimeError, ValueError, TypeError, YAMLError) as e:
        raise ValueError(f"{source}: {e}") from None


def cpu_name(cpuinfo: str | None = None) -> str:
    """The CPU's model name, family and model numbers, widest vector unit and clock, for the captions of timed
    results: a VM's model name alone ("AMD EPYC") has named machines whose matmul peaks differ fourfold."""
    import platform
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as f:
                cpuinfo = f.read()
        except OSError:
            return platform.processor() or "unknown"
    fields = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            break  # the first processor's block describes them all
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    if "model name" not in fields:
        return platform.processor() or "unknown"
    flags = set(fields.get("flags", "").split())
    vector = next((name for flag, name in (("amx_tile", "AMX"), ("avx512_bf16", "AVX-512 BF16"), ("avx512f", "AVX-512"),
                                           ("avx2", "AVX2"), ("avx", "AVX")) if flag in flags), None)
    extra = [f"family {fields['cpu family']} model {fields['model']}" if "cpu family" in fields and "model" in fields
             else None, vector, f"{float(fields['cpu MHz']) / 1000:.1f} GHz" if "cpu MHz" in fields else None]
    detail = ", ".join(e for e in extra if e)
    return f"{fields['model name']} ({detail})" if detail else fields["model name"]


@lru_cache(maxsize=1)
def code_version() -> str:
    """The git commit of this checkout (``-dirty`` with uncommitted changes to tracked files), or the version.
    Read once per process: the code a process runs is what it imported, whatever the checkout becomes later."""
    import subprocess
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        from rwam_drake import __version__
        return f"rwam_drake {__version__} (no git)"
