"""Dataset generation (paper III): for every object, qualified grasps, their simulated labels, and
depth images at random object orientations, written as one HDF5 shard per object.

Each object is a deterministic work unit: its generators derive from (seed, object index), so the
shard is the same whatever the executor, the worker count or the order of completion. A unit
writes `<shard>.h5.partial`, flushes it to disk and renames it into place: a shard that exists is
whole. Killing the run at any moment and rerunning the same command resumes it: whole shards made
with the same configuration are kept, partial or corrupt ones are redone, and nothing is doubled.
The manifest (`manifest.json`) is rebuilt from the shards after every unit.

Layout of a shard (`shards/<index>-<name>.h5`):
  attrs: complete, format, config_hash, unit, name, kind, location, scale, category, seeds...
    (location: ``seed:index`` for procedural objects, ``fixtures:objects/<file>`` for the package's
    fixtures, else the file's path relative to the source folder; see `ObjectRef.portable_location`)
  object/vertices (V,3) f8, object/faces (F,3) i8 -- the object frame (centre of mass at 0)
  grasps/poses (N,4,4) f8 -- hand frame in the object frame; grasps/line (N,) i8
  grasps/<stat> -- every per-grasp array the simulation returns (label, shakes survived, ...)
  images/rotations (K,3,3) f8 -- object orientation of each image; images/depth (K,H,W) f4
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import __version__

FORMAT = 1
MANIFEST = "manifest.json"
SHARDS = "shards"


@dataclass
class GenerateConfig:
    """Everything that determines a dataset's content (its hash names the dataset)."""

    objects: str  #: source string (see grasp6d.sources.discover)
    scale: float | None = None  #: object scale (default: 0.3 for PSB folders, else 1)
    grasps_per_object: int = 1000  #: qualified grasps sampled and simulated per object
    images_per_object: int = 100  #: depth images per object (the paper: 1000)
    seed: int = 0
    shakes: int = 10
    camera: dict = field(default_factory=dict)  #: grasp6d.images.Camera fields (defaults if empty)
    sampling: dict = field(default_factory=dict)  #: extra keyword arguments of sample_qualified
    simulation: dict = field(
        default_factory=dict
    )  #: extra keyword arguments of simulate (the manifest records them all, defaults resolved)
    compression: str | None = None  #: None, "lzf" or "gzip" (images and poses)

    def to_dict(self) -> dict:
        d = asdict(self)
        from .images import Camera

        d["camera"] = Camera(**self.camera).to_dict()  # the full camera, defaults resolved
        # and every simulation parameter: a dataset made under other simulation defaults has
        # another hash, so a resume never mixes labels of two physics settings
        from .hand import Hand
        from .simulation import default_params

        sim = {k: v for k, v in default_params(Hand.default()).items() if k not in ("shakes", "record_every")}
        d["simulation"] = {**sim, **self.simulation}
        return d

    def hash(self) -> str:
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def validate(self) -> None:
        for name in ("grasps_per_object", "images_per_object", "shakes"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
        if self.compression not in (None, "lzf", "gzip"):
            raise ValueError(f"compression must be None, 'lzf' or 'gzip', got {self.compression!r}")
        from .simulation import check_overrides

        check_overrides(self.simulation)


def unit_seed(seed: int, unit: int, stream: str) -> int:
    """A 63-bit seed for one use (`stream`) within one work unit."""
    words = [
        int(seed) & 0xFFFFFFFF,
        int(seed) >> 32,
        int(unit),
        int.from_bytes(stream.encode()[:8].ljust(8, b"\0"), "little") & 0xFFFFFFFF,
    ]
    return int(np.random.SeedSequence(words).generate_state(1, np.uint64)[0] >> np.uint64(1))


def portable_text(text: str, source: str) -> str:
    """`text` (an error message) with the paths of the object source's folder and of the package's
    fixtures taken out: the files it names relative to them, as a shard's `location` names them."""
    from .data import FIXTURES
    from .sources import FIXTURES_PREFIX

    roots = {str(FIXTURES.resolve()): FIXTURES_PREFIX, str(FIXTURES): FIXTURES_PREFIX}
    if not source.startswith("procedural:") and source != "fixtures":
        src = Path(source)
        folder = src if src.is_dir() else src.parent
        roots |= {str(folder.resolve()): "", str(folder): ""}
    for root in sorted(roots, key=len, reverse=True):  # the longest first: a folder inside another
        if root not in ("", "."):
            text = text.replace(root + os.sep, roots[root])
    return text


def shard_name(unit: int, name: str) -> str:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:60]
    return f"{unit:06d}-{safe}.h5"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Writes a file (text or bytes) so that it is either the old or the new one, never half, and
    the rename is on disk before returning (manifests, checkpoints, metrics)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def read_shard_summary(path: Path, config_hash: str) -> dict | None:
    """The summary of a whole shard made with `config_hash`, or None if it is partial, corrupt or
    from another configuration."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("complete") != 1 or f.attrs.get("config_hash") != config_hash:
                return None
            n = f["grasps/poses"].shape[0]
            k = f["images/depth"].shape[0]
            labels = f["grasps/label"][()] if "grasps/label" in f else np.zeros(0, np.int8)
            names = json.loads(f.attrs["label_names"]) if "label_names" in f.attrs else []
            if len(labels) != n or f["images/rotations"].shape[0] != k:
                return None
            counts = {nm: int((labels == i).sum()) for i, nm in enumerate(names)}
            return {
                "unit": int(f.attrs["unit"]),
                "name": str(f.attrs["name"]),
                "shard": f"{SHARDS}/{path.name}",
                "grasps": int(n),
                "images": int(k),
                "labels": counts,
                "seconds": json.loads(f.attrs["seconds"]),
            }
    except (OSError, KeyError, ValueError):
        return None


#: Per-grasp simulation outputs that are not deterministic (timings): kept out of the shards,
#: which must be identical from run to run.
NONDETERMINISTIC = ("cpu_seconds",)


def _label_grasps(hand, obj, poses, cfg: GenerateConfig, seed: int, threads):
    """Simulates the grasps: (dict of per-grasp arrays, label names, CPU seconds)."""
    from .simulation import simulate

    res = simulate(hand, obj, poses, shakes=cfg.shakes, seed=seed, threads=threads, **cfg.simulation)
    arrays = res.arrays()
    cpu = float(np.sum(arrays["cpu_seconds"])) if "cpu_seconds" in arrays else 0.0
    for k in NONDETERMINISTIC:
        arrays.pop(k, None)
    return arrays, list(res.label_names), cpu


def run_unit(cfg_dict: dict, unit: int, ref_dict: dict, out: str, threads: int | None) -> dict:
    """Makes one shard (or a skip record for an object that cannot be loaded). Runs in a worker."""
    import h5py

    from .hand import Hand
    from .images import Camera, random_rotations, render_depth
    from .sampling import sample_qualified_with_stats
    from .sources import ObjectRef

    cfg = GenerateConfig(**cfg_dict)
    chash = cfg.hash()
    ref = ObjectRef(**ref_dict)
    shard_dir = Path(out) / SHARDS
    final = shard_dir / shard_name(unit, ref.name)
    t0 = time.perf_counter()
    try:
        obj = ref.load()
    except Exception as e:  # a broken mesh is skipped with its reason, never crashing the run
        reason = portable_text(f"{type(e).__name__}: {e}", cfg.objects)
        write_atomic(
            shard_dir / (final.stem + ".skip.json"),
            json.dumps({"unit": unit, "name": ref.name, "reason": reason, "config_hash": chash}),
        )
        return {"unit": unit, "name": ref.name, "skipped": reason}
    hand = Hand.default()
    t1 = time.perf_counter()
    poses, stats = sample_qualified_with_stats(
        hand, obj, cfg.grasps_per_object, seed=unit_seed(cfg.seed, unit, "sample"), threads=threads, **cfg.sampling
    )
    t2 = time.perf_counter()
    arrays, names, cpu_sim = _label_grasps(hand, obj, poses, cfg, unit_seed(cfg.seed, unit, "simulate"), threads)
    t3 = time.perf_counter()
    camera = Camera(**cfg.camera)
    rotations = random_rotations(cfg.images_per_object, seed=unit_seed(cfg.seed, unit, "images"))
    depth = render_depth(obj, rotations, camera=camera, threads=threads)
    t4 = time.perf_counter()
    seconds = {"load": t1 - t0, "sample": t2 - t1, "simulate": t3 - t2, "render": t4 - t3, "simulate_cpu": cpu_sim}
    partial = final.with_name(final.name + ".partial")
    comp = {"compression": cfg.compression} if cfg.compression else {}
    with h5py.File(partial, "w", track_order=True) as f:
        a = f.attrs
        a["format"], a["config_hash"], a["unit"], a["code_version"] = FORMAT, chash, unit, __version__
        # the object reference, its location as a dataset records it (relative to the source
        # named by the config, or in the package's fixtures): no path of this machine
        for k, v in {**ref.to_dict(), "location": ref.portable_location(cfg.objects)}.items():
            a[k] = v
        a["label_names"] = json.dumps(names)
        a["camera"] = json.dumps(camera.to_dict())
        a["seconds"] = json.dumps({k: round(v, 4) for k, v in seconds.items()})
        a["sampling_lines"] = int(stats.lines)
        a["sampling_positions"] = int(stats.line_positions.sum())
        f.create_dataset("object/vertices", data=obj.vertices, track_times=False)
        f.create_dataset("object/faces", data=obj.faces, track_times=False)
        f["object"].attrs["input_center"] = obj.input_center
        f["object"].attrs["volume"] = obj.volume
        f.create_dataset("grasps/poses", data=poses, track_times=False, **comp)
        f.create_dataset("grasps/line", data=stats.line, track_times=False)
        for k, v in arrays.items():
            f.create_dataset(f"grasps/{k}", data=v, track_times=False)
        f.create_dataset("images/rotations", data=rotations, track_times=False)
        chunks = (1, *depth.shape[1:]) if len(depth) else None
        f.create_dataset("images/depth", data=depth, chunks=chunks, track_times=False, **comp)
        a["complete"] = 1
        f.flush()
    with open(partial, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(partial, final)
    _fsync_dir(shard_dir)
    summary = read_shard_summary(final, chash)
    assert summary is not None, f"shard {final} did not read back"
    return summary


def build_manifest(out: Path, cfg: GenerateConfig, refs) -> dict:
    """Scans the shards (the source of truth) and writes the manifest atomically."""
    chash = cfg.hash()
    shard_dir = out / SHARDS
    objects, skipped = [], []
    totals: dict[str, int] = {}
    for unit, ref in enumerate(refs):
        final = shard_dir / shard_name(unit, ref.name)
        s = read_shard_summary(final, chash) if final.exists() else None
        if s is not None:
            objects.append(s)
            for k, v in s["labels"].items():
                totals[k] = totals.get(k, 0) + v
            continue
        skip = final.with_name(final.stem + ".skip.json")
        if skip.exists():
            rec = json.loads(skip.read_text())
            if rec.get("config_hash") == chash:
                skipped.append(rec)
    manifest = {
        "format": FORMAT,
        "code_version": __version__,
        "config": cfg.to_dict(),
        "config_hash": chash,
        "units": len(refs),
        "done": len(objects) + len(skipped),
        "objects": objects,
        "skipped": skipped,
        "labels": totals,
        "grasps": sum(o["grasps"] for o in objects),
        "images": sum(o["images"] for o in objects),
    }
    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1))
    return manifest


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
        skip = final.with_name(final.stem + ".skip.json")
        if final.exists() and read_shard_summary(final, chash) is not None:
            continue
        if skip.exists() and json.loads(skip.read_text()).get("config_hash") == chash:
            continue
        if final.exists():
            final.unlink()  # corrupt or stale: redo
        todo.append(unit)
    return todo


def generate(
    cfg: GenerateConfig,
    out: Path,
    workers: int | None = None,
    executor: str = "local",
    progress: bool = True,
    ray_address: str | None = None,
) -> dict:
    """Generates (or resumes) the dataset of `cfg` in `out`; returns the manifest."""
    from .sources import discover

    cfg.validate()
    out = Path(out)
    (out / SHARDS).mkdir(parents=True, exist_ok=True)
    old = out / MANIFEST
    if old.exists():
        prev = json.loads(old.read_text())
        if prev.get("config_hash") != cfg.hash():
            raise ValueError(
                f"{out} holds a dataset made with another configuration (hash {prev.get('config_hash')}, now {cfg.hash()}); "
                "use another --out, or the same options as before to resume"
            )
    refs = discover(cfg.objects, cfg.scale)
    if not refs:
        raise ValueError(f"no objects in {cfg.objects!r}")
    todo = pending_units(out, cfg, refs)
    manifest = build_manifest(out, cfg, refs)
    if not todo:
        return manifest
    workers = workers or os.cpu_count() or 1
    threads = 1 if workers > 1 else None  # one Rust thread per worker process, or all cores
    cfg_dict = asdict(cfg)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(refs), initial=len(refs) - len(todo), unit="obj", desc="generate", dynamic_ncols=True)
    counts = dict(manifest["labels"])
    grasps = 0
    t0 = time.perf_counter()

    def done(summary: dict) -> None:
        nonlocal grasps
        if "skipped" in summary:
            print(f"skipped object {summary['unit']} ({summary['name']}): {summary['skipped']}", file=sys.stderr)
        else:
            grasps += summary["grasps"]
            for k, v in summary["labels"].items():
                counts[k] = counts.get(k, 0) + v
        build_manifest(out, cfg, refs)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(
                {**counts, "grasps/s": f"{grasps / max(time.perf_counter() - t0, 1e-9):.0f}"}, refresh=False
            )

    try:
        if executor == "ray":
            _run_ray(cfg_dict, todo, refs, out, done, ray_address)
        elif executor == "local" and workers == 1:
            for u in todo:
                done(run_unit(cfg_dict, u, refs[u].to_dict(), str(out), threads))
        elif executor == "local":
            import multiprocessing as mp

            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
                futures = {pool.submit(run_unit, cfg_dict, u, refs[u].to_dict(), str(out), threads) for u in todo}
                while futures:
                    finished, futures = wait(futures, return_when=FIRST_COMPLETED)
                    for f in finished:
                        done(f.result())
        else:
            raise ValueError(f"executor must be 'local' or 'ray', got {executor!r}")
    finally:
        if bar is not None:
            bar.close()
    return build_manifest(out, cfg, refs)


def _run_ray(cfg_dict, todo, refs, out: Path, done, address: str | None) -> None:
    try:
        import ray
    except ImportError as e:
        raise RuntimeError("the Ray executor needs the extra: pip install 'grasp6d[ray]'") from e
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_unit)
    pending = [remote.remote(cfg_dict, u, refs[u].to_dict(), str(out), 1) for u in todo]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for r in ready:
            done(ray.get(r))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d generate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--objects",
        required=True,
        help="procedural:N[:SEED], fixtures, a mesh file, or a folder (PSB, URDF objects, meshes)",
    )
    ap.add_argument(
        "--out", required=True, type=Path, help="dataset folder (created; rerun the same command to resume)"
    )
    ap.add_argument("--grasps-per-object", type=int, default=1000)
    ap.add_argument(
        "--images-per-object", type=int, default=100, help="depth images per object (paper: 1000; default %(default)s)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shakes", type=int, default=10)
    ap.add_argument("--scale", type=float, help="object scale (default 0.3 for a PSB folder, else 1)")
    ap.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    ap.add_argument("--executor", choices=("local", "ray"), default="local")
    ap.add_argument("--ray-address", help="ray.init(address=...) (default: start Ray locally)")
    ap.add_argument("--compression", choices=("lzf", "gzip"), help="compress images and poses")
    ap.add_argument(
        "--sim",
        action="append",
        metavar="NAME=VALUE",
        help="a simulation parameter override (repeatable), e.g. dt=0.0041667 simplified_friction=false; see grasp6d.simulation.default_params()",
    )
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    from .simulation import parse_overrides

    try:
        cfg = GenerateConfig(
            objects=a.objects,
            scale=a.scale,
            grasps_per_object=a.grasps_per_object,
            images_per_object=a.images_per_object,
            seed=a.seed,
            shakes=a.shakes,
            compression=a.compression,
            simulation=parse_overrides(a.sim),
        )
        m = generate(
            cfg, a.out, workers=a.workers, executor=a.executor, progress=not a.no_progress, ray_address=a.ray_address
        )
    except (ValueError, FileNotFoundError) as e:
        print(f"grasp6d generate: {e}", file=sys.stderr)
        return 2
    total = max(sum(m["labels"].values()), 1)
    fr = ", ".join(f"{k} {v} ({100 * v / total:.1f} %)" for k, v in m["labels"].items())
    print(
        f"{m['done']}/{m['units']} objects ({len(m['skipped'])} skipped), {m['grasps']} grasps: {fr}; {m['images']} images -> {a.out}"
    )
    return 0
