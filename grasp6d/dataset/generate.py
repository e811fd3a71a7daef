"""Dataset generation (paper III): for every object, qualified grasps, their simulated labels, and
depth images at random object orientations, written as one shard per object (`schema`).

Each object is a deterministic work unit: its generators derive from (seed, object index), so the
shard is the same whatever the executor, the worker count or the order of completion. Killing the
run at any moment and rerunning the same command resumes it: whole shards made with the same
configuration are kept, partial or corrupt ones are redone, and nothing is doubled. The manifest
is rebuilt from the shards (the source of truth) when a run starts and ends, and brought up to date
after every unit.
"""

from __future__ import annotations

import ctypes
import json
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path

import h5py
from tqdm import tqdm

from .._internal import seeds
from .._internal.io import write_atomic
from ..geometry.depth import Camera, random_rotations, render_depth
from ..geometry.hand import Hand
from ..geometry.sampling import sample_qualified_with_stats, sampling_defaults
from ..objects.sources import ObjectRef, discover_parts, portable_source, portable_text
from ..simulation import check_overrides, current_names, default_params, simulate
from .schema import (
    MANIFEST,
    NONDETERMINISTIC,
    SHARDS,
    config_hash,
    path_config_hash,
    read_shard_summary,
    shard_attrs,
    shard_name,
    write_manifest,
    write_shard,
)


@dataclass
class GenerateConfig:
    """Everything that determines a dataset's content (its hash names the dataset)."""

    objects: str  #: source string (see grasp6d.objects.discover)
    scale: float | None = None  #: object scale (default: 0.3 for PSB folders, else 1)
    grasps_per_object: int = 1000  #: qualified grasps sampled and simulated per object
    images_per_object: int = 100  #: depth images per object (the paper: 1000)
    seed: int = 0
    shakes: int = 10
    camera: dict = field(default_factory=dict)  #: grasp6d.Camera fields (defaults if empty)
    sampling: dict = field(default_factory=dict)  #: extra keyword arguments of sample_qualified (`spacing`, ...)
    #: extra keyword arguments of simulate (the manifest records them all, defaults resolved)
    simulation: dict = field(default_factory=dict)
    compression: str | None = None  #: None, "lzf" or "gzip" (images and poses)
    #: the hand (`Hand.record()`: name, digest, URDF and actuation texts); None: the paper's
    #: RobotiQ 3-finger, which is then not written into the configuration (its hash stays as it was
    #: before hands were recorded)
    hand: dict | None = None

    def __post_init__(self):
        self.simulation = current_names(self.simulation)
        if self.hand is not None and Hand.from_record(self.hand).is_default:
            self.hand = None

    def the_hand(self) -> Hand:
        """The dataset's hand (the default RobotiQ 3-finger when `hand` is None)."""
        return Hand.from_record(self.hand)

    def to_dict(self) -> dict:
        """The configuration with the camera, every sampling option and every simulation
        parameter resolved: a dataset made under other defaults has another hash, so a resume
        never mixes grasps or labels of two settings."""
        d = asdict(self)
        if d["hand"] is None:
            del d["hand"]
        hand = self.the_hand()
        d["camera"] = Camera(**self.camera).to_dict()
        sampling = {**sampling_defaults(hand), **self.sampling}
        d["sampling"] = {k: list(v) if isinstance(v, tuple) else v for k, v in sampling.items()}
        sim = {k: v for k, v in default_params(hand).items() if k not in ("shakes", "record_every")}
        d["simulation"] = {**sim, **self.simulation}
        return d

    def hash(self) -> str:
        """The configuration's hash, which names the dataset and its shards."""
        return config_hash(self.to_dict())

    def validate(self) -> None:
        """Refuses negative counts, an unknown compression, and unknown simulation or sampling options."""
        for name in ("grasps_per_object", "images_per_object", "shakes"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
        if self.compression not in (None, "lzf", "gzip"):
            raise ValueError(f"compression must be None, 'lzf' or 'gzip', got {self.compression!r}")
        check_overrides(self.simulation, self.the_hand())
        unknown = set(self.sampling) - set(sampling_defaults())
        if unknown:
            raise ValueError(f"unknown sampling option(s) {sorted(unknown)}; known: {sorted(sampling_defaults())}")


def _skip_file(final: Path) -> Path:
    return final.with_name(final.stem + ".skip.json")


def _skip_entry(unit: int, name: str, reason: str, chash: str) -> dict:
    """A skip record: its file beside the shards, and the manifest's entry."""
    return {"unit": unit, "name": name, "reason": reason, "config_hash": chash}


def _skip_record(final: Path, unit: int, ref: ObjectRef, reason: str, chash: str) -> dict:
    """Records an object that cannot be loaded (with its reason), so that a resume skips it too."""
    write_atomic(_skip_file(final), json.dumps(_skip_entry(unit, ref.name, reason, chash)))
    return {"unit": unit, "name": ref.name, "skipped": reason}


#: The arguments of `run_unit` before its thread count: (config, unit, object reference, out folder).
_Unit = tuple[dict, int, dict, str]


def run_unit(cfg_dict: dict, unit: int, ref_dict: dict, out: str, threads: int | None) -> dict:
    """Makes one shard (or a skip record for an object that cannot be loaded). Runs in a worker."""
    cfg = GenerateConfig(**cfg_dict)
    chash = cfg.hash()
    ref = ObjectRef(**ref_dict)
    final = Path(out) / SHARDS / shard_name(unit, ref.name)
    t0 = time.perf_counter()
    try:
        obj = ref.load()
    except Exception as e:  # a broken mesh is skipped with its reason, never crashing the run
        return _skip_record(final, unit, ref, portable_text(f"{type(e).__name__}: {e}", cfg.objects), chash)
    hand = cfg.the_hand()
    t1 = time.perf_counter()
    sample_seed = seeds.item_seed(cfg.seed, "unit-sample", unit)
    poses, stats = sample_qualified_with_stats(
        hand, obj, cfg.grasps_per_object, seed=sample_seed, threads=threads, **cfg.sampling
    )
    t2 = time.perf_counter()
    res = simulate(
        hand,
        obj,
        poses,
        shakes=cfg.shakes,
        seed=seeds.item_seed(cfg.seed, "unit-simulate", unit),
        threads=threads,
        **cfg.simulation,
    )
    arrays = {k: v for k, v in res.arrays().items() if k not in NONDETERMINISTIC}
    t3 = time.perf_counter()
    camera = Camera(**cfg.camera)
    rotations = random_rotations(cfg.images_per_object, seed=seeds.item_seed(cfg.seed, "unit-images", unit))
    depth = render_depth(obj, rotations, camera=camera, threads=threads)
    t4 = time.perf_counter()
    seconds = {"load": t1 - t0, "sample": t2 - t1, "simulate": t3 - t2, "render": t4 - t3}
    seconds["simulate_cpu"] = float(res.cpu_seconds.sum())
    # the object reference with its location as a dataset records it (relative to the source
    # named by the config, or in the package's fixtures): no path of this machine
    ref_attrs = {**ref.to_dict(), "location": ref.portable_location(cfg.objects)}
    attrs = shard_attrs(chash, unit, ref_attrs, res.label_names, camera.to_dict(), seconds)
    attrs |= {"sampling_lines": int(stats.lines), "sampling_positions": int(stats.line_positions.sum())}
    grasps = {"line": stats.line, **arrays}
    write_shard(final, attrs, obj, poses, grasps, rotations, depth, cfg.compression)
    summary = read_shard_summary(final, chash)
    assert summary is not None, f"shard {final} did not read back"
    return summary


def _is_skipped(final: Path, chash: str) -> dict | None:
    """The skip record of a unit made with `chash`, if there is one."""
    skip = _skip_file(final)
    if skip.exists():
        record = json.loads(skip.read_text())
        if record.get("config_hash") == chash:
            return record
    return None


def build_manifest(out: Path, cfg: GenerateConfig, refs, mix: list[dict], former: list[str]) -> dict:
    """Scans the shards (the source of truth) and writes the manifest atomically; `mix` is
    `source_mix` of the sources, `former` the data's former names (`_check_resumable`)."""
    chash = cfg.hash()
    objects, skipped = [], []
    for unit, ref in enumerate(refs):
        final = out / SHARDS / shard_name(unit, ref.name)
        s = read_shard_summary(final, chash) if final.exists() else None
        if s is not None:
            objects.append(s)
        elif (record := _is_skipped(final, chash)) is not None:
            skipped.append(record)
    return write_manifest(out, cfg.to_dict(), len(refs), objects, skipped, mix, former)


def source_mix(parts: list[tuple[str, list[ObjectRef]]]) -> list[dict]:
    """How many objects, of which kinds, each single source gave (`discover_parts`; in order, a
    folder by its name only)."""
    return [
        {"source": portable_source(part), "objects": len(refs), "kinds": sorted({r.kind for r in refs})}
        for part, refs in parts
    ]


def pending_units(out: Path, cfg: GenerateConfig, refs) -> list[int]:
    """Units with no whole shard (or skip record) for this configuration; removes leftovers
    (partial files, shards from a half-finished write or another configuration)."""
    chash = cfg.hash()
    shard_dir = out / SHARDS
    for p in shard_dir.glob("*.partial"):
        p.unlink()
    todo = []
    for unit, ref in enumerate(refs):
        final = shard_dir / shard_name(unit, ref.name)
        if final.exists() and read_shard_summary(final, chash) is not None:
            continue
        if _is_skipped(final, chash) is not None:
            continue
        if final.exists():
            final.unlink()  # corrupt or stale: redo
        todo.append(unit)
    return todo


class _Progress:
    """After each unit: the unit's summary (or skip record) added to the manifest, which is
    written again, the skip reported, the bar moved (without a bar, a line on stderr every
    `LOG_MINUTES`, for runs in the background). The manifest starts as `build_manifest`'s scan
    of the shards: scanning them after every unit would cost time in the square of their number."""

    LOG_MINUTES = 10.0

    def __init__(
        self,
        out: Path,
        cfg: GenerateConfig,
        refs,
        mix: list[dict],
        former: list[str],
        manifest: dict,
        show: bool,
    ):
        self.out, self.refs, self.mix, self.former = out, refs, mix, former
        self.config, self.chash = cfg.to_dict(), cfg.hash()
        self.objects = {s["unit"]: s for s in manifest["objects"]}
        self.skipped = {s["unit"]: s for s in manifest["skipped"]}
        self.counts = dict(manifest["labels"])
        self.grasps, self.t0, self.units = 0, time.perf_counter(), 0
        self.last_log = self.t0
        self.bar = (
            tqdm(total=len(refs), initial=self.done, unit="obj", desc="generate", dynamic_ncols=True) if show else None
        )

    @property
    def done(self) -> int:
        """Units with a shard or a skip record."""
        return len(self.objects) + len(self.skipped)

    def __call__(self, summary: dict) -> None:
        unit = summary["unit"]
        if "skipped" in summary:
            print(f"skipped object {unit} ({summary['name']}): {summary['skipped']}", file=sys.stderr)
            self.skipped[unit] = _skip_entry(unit, summary["name"], summary["skipped"], self.chash)
        else:
            self.objects[unit] = summary
            self.grasps += summary["grasps"]
            for k, v in summary["labels"].items():
                self.counts[k] = self.counts.get(k, 0) + v
        write_manifest(
            self.out,
            self.config,
            len(self.refs),
            [self.objects[u] for u in sorted(self.objects)],
            [self.skipped[u] for u in sorted(self.skipped)],
            self.mix,
            self.former,
        )
        self.units += 1
        now = time.perf_counter()
        if self.bar is None and now - self.last_log >= 60 * self.LOG_MINUTES:
            self.last_log = now
            print(self.line(now), file=sys.stderr, flush=True)
        if self.bar is not None:
            rate = self.grasps / max(time.perf_counter() - self.t0, 1e-9)
            self.bar.update(1)
            self.bar.set_postfix({**self.counts, "grasps/s": f"{rate:.0f}"}, refresh=False)

    def line(self, now: float) -> str:
        """Where the run stands: objects done, this run's rate and the time left at that rate."""
        hours = max(now - self.t0, 1e-9) / 3600
        rate, left = self.units / hours, len(self.refs) - self.done
        eta = f"{left / rate:.1f} h left" if rate > 0 else "no estimate yet"
        return (
            f"{time.strftime('%Y-%m-%d %H:%M')} generate: {self.done}/{len(self.refs)} objects, "
            f"{rate:.0f} objects/h and {self.grasps / (3600 * hours):.0f} grasps/s in this run, {eta}"
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_resumable(out: Path, cfg: GenerateConfig) -> list[str]:
    """The former names of the dataset in `out` (none for a new one). Refuses one of another
    configuration; renames one named with its source's paths (`path_config_hash`)."""
    old = out / MANIFEST
    if not old.exists():
        return []
    prev = json.loads(old.read_text())
    have, want, former = prev.get("config_hash"), cfg.hash(), list(prev.get("former_hashes", []))
    if have == want:
        return former
    if have == path_config_hash(cfg.to_dict()):
        _rename(out, have, want)
        return [*former, have]
    raise ValueError(
        f"{out} holds a dataset made with another configuration (hash {have}, now {want}); "
        "use another --out, or the same options as before to resume"
    )


def _rename(out: Path, old: str, new: str) -> None:
    """Gives the shards and skip records named `old` the name `new` (their content stays); a
    rename cut short is taken up by the next resume, which still finds the old manifest."""
    for shard in sorted((out / SHARDS).glob("*.h5")):
        try:
            with h5py.File(shard, "r+") as f:
                if f.attrs.get("config_hash") == old:
                    f.attrs["config_hash"] = new
        except OSError:
            continue  # not a whole shard: pending_units redoes it
    for skip in sorted((out / SHARDS).glob("*.skip.json")):
        record = json.loads(skip.read_text())
        if record.get("config_hash") == old:
            write_atomic(skip, json.dumps({**record, "config_hash": new}))


def generate(
    cfg: GenerateConfig,
    out: Path,
    workers: int | None = None,
    executor: str = "local",
    progress: bool = True,
    ray_address: str | None = None,
) -> dict:
    """Generates (or resumes) the dataset of `cfg` in `out`; returns the manifest."""
    cfg.validate()
    out = Path(out)
    (out / SHARDS).mkdir(parents=True, exist_ok=True)
    former = _check_resumable(out, cfg)
    parts = discover_parts(cfg.objects, cfg.scale)
    refs, mix = [ref for _, found in parts for ref in found], source_mix(parts)
    if not refs:
        raise ValueError(f"no objects in {cfg.objects!r}")
    todo = pending_units(out, cfg, refs)
    manifest = build_manifest(out, cfg, refs, mix, former)
    if not todo:
        return manifest
    if executor not in ("local", "ray"):
        raise ValueError(f"executor must be 'local' or 'ray', got {executor!r}")
    workers = workers or os.cpu_count() or 1
    threads = 1 if workers > 1 else None  # one Rust thread per worker process, or all cores
    done = _Progress(out, cfg, refs, mix, former, manifest, progress)
    units: list[_Unit] = [(asdict(cfg), u, refs[u].to_dict(), str(out)) for u in todo]
    try:
        if executor == "ray":
            _run_ray(units, done, ray_address)
        elif workers == 1:
            for unit in units:
                done(run_unit(*unit, threads))
        else:
            _run_processes(units, done, workers, threads)
    finally:
        done.close()
    return build_manifest(out, cfg, refs, mix, former)


def _die_with_parent(parent: int) -> None:
    """A worker's initializer: the worker ends with the generator. Killed (SIGKILL, SIGTERM), the
    generator runs no clean-up, and its workers would go on simulating units whose results nobody
    collects; on Linux the kernel kills them when it dies (PR_SET_PDEATHSIG), elsewhere a killed
    run leaves them to finish their unit."""
    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
    if os.getppid() != parent:  # it died before the line above
        os._exit(1)


def _run_processes(units: list[_Unit], done: Callable[[dict], None], workers: int, threads: int | None) -> None:
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_die_with_parent, initargs=(os.getpid(),)
    ) as pool:
        futures = {pool.submit(run_unit, *unit, threads) for unit in units}
        while futures:
            finished, futures = wait(futures, return_when=FIRST_COMPLETED)
            for f in finished:
                done(f.result())


def _run_ray(units: list[_Unit], done: Callable[[dict], None], address: str | None) -> None:
    try:
        import ray  # the optional extra grasp6d[ray]
    except ImportError as e:
        raise RuntimeError("the Ray executor needs the extra: pip install 'grasp6d[ray]'") from e
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_unit)
    pending = [remote.remote(*unit, 1) for unit in units]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for r in ready:
            done(ray.get(r))
