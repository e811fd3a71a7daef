"""Seeds: every random choice comes from a generator derived from (seed, stream, item index), so
results never depend on the thread count, the worker count or the order of completion.

`seed_sequence(seed, stream, index)` is the one derivation; `rng` gives its numpy generator and
`item_seed` a 63-bit integer seed (for the Rust core and `random_rotations`). A stream is one use
of randomness: a salt that keeps it apart from the others, and the order of the entropy words
after the seed. Each stream keeps the words it had when it was introduced, so that every dataset
and model made before can be made again bit for bit:

    layout        entropy words
    seed          [seed]
    salt          [seed, salt]
    index,salt    [seed, index, salt]
    salt,index    [seed, salt, index]
    seed32        [seed mod 2**32, seed // 2**32, index, salt]

The Rust core derives its own per-item generators the same way: `Rng::for_item(seed, stream,
index)` (rust/core/src/rng.rs), xoshiro256** seeded through SplitMix64 from
``seed ^ stream * 0xD6E8FEB86659FD93``, then ``index * 0xA0761D6478BD642F``. Its streams are a
sampling line (`STREAM` in sampling.rs, 0x5A4D504C; index: the line) and a simulated grasp's
shakes (`SHAKE_STREAM` in sim/protocol.rs, 0x5348414B; index: the grasp in its batch). The seeds it
gets for a dataset unit are `item_seed(seed, "unit-sample", unit)` and `"unit-simulate"`.

torch draws from `torch.manual_seed(seed)`, set before a network is built (training: weights and
dropout; the toy problem).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Stream:
    salt: int
    layout: str  #: see the module docstring
    use: str


#: Every stream of the package, by name.
STREAMS: dict[str, Stream] = {
    "rotations": Stream(0, "seed", "random_rotations(k, seed): image orientations, uniform on SO(3)"),
    "nudge": Stream(0x4E554447, "salt,index", "bench convergence: the chaos floor's 0.1 mm moves (index: the object)"),
    "procedural": Stream(0x6F626A, "index,salt", "a procedural object's shape (index: the object)"),
    "unit-sample": Stream(0x706D6173, "seed32", "a dataset unit's qualified sampling (index: the unit)"),
    "unit-simulate": Stream(0x756D6973, "seed32", "a dataset unit's simulated shakes (index: the unit)"),
    "unit-images": Stream(0x67616D69, "seed32", "a dataset unit's image orientations (index: the unit)"),
    "synthetic": Stream(0x5A, "index,salt", "a synthetic test object, its grasps and images (index: the unit)"),
    "split-objects": Stream(0x5EED, "salt", "the seen / unseen split of the objects"),
    "split-seen": Stream(1, "salt,index", "a seen object's image and grasp splits (index: the object)"),
    "split-unseen": Stream(2, "salt,index", "an unseen object's balanced grasps (index: the object)"),
    "split-loose": Stream(
        3, "salt,index", "a seen object's loose grasps' split, as training negatives (index: the object)"
    ),
    "epoch": Stream(0x7EA1, "index,salt", "a training epoch's sample order (index: the epoch)"),
    "part-draws": Stream(0xC1A5, "index,salt", "the images and grasps drawn to measure a part (index: the part)"),
    "image-reliance": Stream(0x1A6E, "index,salt", "the pairs image_reliance swaps images of (index: the part)"),
    "label-mix": Stream(0x313C, "salt", "the images label_mix pairs with every grasp of an object"),
    "bootstrap": Stream(0xB007, "salt", "bootstrap intervals of an accuracy"),
    "planning-problems": Stream(0x9B, "salt", "the planning study's problems"),
    "planning-uniform": Stream(0xBA5E, "salt", "the planning study's uniform random poses"),
    "verify": Stream(0x5E1F, "salt", "verified planning's shakes (never those an evaluation tests with)"),
    "ceiling": Stream(0xCE11, "salt", "the label ceiling's sample of a dataset's grasps"),
    "ceiling-moves": Stream(
        0xCE12, "salt,index", "the label ceiling's small moves of an object's grasps (index: the object)"
    ),
    "ceiling-shakes": Stream(0xCE13, "salt,index", "the label ceiling's shakes (index: the repeat)"),
    "majority": Stream(
        0xCE14, "salt,index", "Table I against majority labels: its grasps, images and moves (index: the part)"
    ),
    "soft-moves": Stream(
        0x50F1, "salt,index", "soft labels: the small moves of an object's grasps (index: the object)"
    ),
    "soft-shakes": Stream(0x50F2, "salt,index", "soft labels: the shakes (index: the repeat)"),
    "verify-problems": Stream(0x5E20, "salt,index", "the planning study's verification seeds (index: the problem)"),
    "toy-train": Stream(0x70E, "salt", "the toy problem's training matrices"),
    "toy-test": Stream(0x7E57, "salt", "the toy problem's test and ascent matrices"),
    "toy-ascent": Stream(0xA5C, "salt", "the toy problem's ascent starts"),
    "toy-figure": Stream(0xF16, "salt", "the toy problem's figure's starts"),
    "plane": Stream(0x91A4E, "salt", "a frame's support plane: RANSAC's samples"),
    "frame-noise": Stream(0xF4A3E, "salt,index", "a synthetic frame's sensor noise and dropouts (index: the frame)"),
    "frame-scene": Stream(
        0xF4A3F, "salt,index", "a synthetic frame's stable pose and camera placement (index: the frame)"
    ),
    "frame-effects": Stream(
        0xF4A40,
        "salt,index",
        "the frame-effects study: an object's grasps, their shakes and balance (index: the object)",
    ),
}


def seed_sequence(seed: int, stream: str, index: int | None = None) -> np.random.SeedSequence:
    """numpy's SeedSequence of `stream` (a name of STREAMS) for item `index` under `seed`."""
    s = STREAMS[stream]
    seed = int(seed)
    if s.layout == "seed":
        return np.random.SeedSequence(seed)
    if s.layout == "salt":
        if index is not None:
            raise ValueError(f"stream {stream!r} takes no item index")
        return np.random.SeedSequence([seed, s.salt])
    if index is None:
        raise ValueError(f"stream {stream!r} needs an item index")
    words = {
        "index,salt": [seed, int(index), s.salt],
        "salt,index": [seed, s.salt, int(index)],
        "seed32": [seed & 0xFFFFFFFF, seed >> 32, int(index), s.salt],
    }[s.layout]
    return np.random.SeedSequence(words)


def rng(seed: int, stream: str, index: int | None = None) -> np.random.Generator:
    """The numpy generator of `stream` for item `index` under `seed`."""
    return np.random.default_rng(seed_sequence(seed, stream, index))


def item_seed(seed: int, stream: str, index: int | None = None) -> int:
    """A 63-bit integer seed of `stream` for item `index` under `seed` (for the Rust core)."""
    return int(seed_sequence(seed, stream, index).generate_state(1, np.uint64)[0] >> np.uint64(1))
