"""Watchable replays of one simulated grasp, headless: an animated GIF or a strip of frames of
the hand's collision boxes (grey palm, blue phalanges) and the object (orange), in the object's
initial hand frame (hand +z up, seen across the fingers' curl plane by default), each frame
titled with its time and phase.

    rep = grasp6d.simulation.replay(hand, obj, pose, seed=0, index=i)
    grasp6d.viz.animation.save_gif(rep, hand, obj, "grasp.gif")
    grasp6d.viz.animation.save_strip(rep, hand, obj, "grasp.png", frames=8)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from ..geometry.hand import core_hand, shape_mesh
from ..objects.mesh import core_object
from .figures import draw_meshes, pyplot, save_figure

# trimesh is imported where meshes are built, as in `figures`: about two seconds to import.

PALM_RGB = (0.55, 0.55, 0.6)
FINGER_RGB = (0.25, 0.45, 0.85)
OBJECT_RGB = (0.95, 0.55, 0.2)


def link_shapes(hand) -> list[tuple[int, np.ndarray, np.ndarray, tuple, tuple | None]]:
    """Each collision shape as (link index, pose in the link frame (4, 4), half extents (3,),
    its `shape_kinds` entry, its `shape_hulls` entry: a mesh's convex piece, or None)."""
    core = core_hand(hand)
    q = np.zeros(len(core.joint_names))
    links = core.link_poses(q)
    poses, half, link = core.boxes(q)
    kinds, hulls = core.shape_kinds, core.shape_hulls
    return [(int(k), np.linalg.inv(links[k]) @ poses[i], half[i], kinds[i], hulls[i]) for i, k in enumerate(link)]


def _object_mesh(obj):
    import trimesh  # cost: see the module's imports

    shape = core_object(obj)
    return trimesh.Trimesh(np.asarray(shape.vertices), np.asarray(shape.faces), process=False)


def _view_frame(rep) -> np.ndarray:
    """The transform from the replay's frame (the object's initial frame) to the initial hand frame."""
    return np.linalg.inv(rep.links[0, 0])


def _scene(rep, hand, obj, k: int):
    M = _view_frame(rep)
    meshes = []
    mesh = _object_mesh(obj)
    mesh.apply_transform(M @ rep.object[k])
    meshes.append((mesh, OBJECT_RGB, 0.95))
    moving = {link for links in core_hand(hand).finger_links for link in links}
    for link, in_link, half, kind, hull in link_shapes(hand):
        palm = link not in moving
        meshes.append(
            (
                shape_mesh(kind, half, M @ rep.links[k][link] @ in_link, hull),
                PALM_RGB if palm else FINGER_RGB,
                0.35 if palm else 0.85,
            )
        )
    return meshes


def _bounds(rep, hand, obj) -> tuple[np.ndarray, float]:
    """A fixed view for every frame: the region the hand sweeps (initial hand frame)."""
    M = _view_frame(rep)
    p = rep.links[:, :, :3, 3].reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
    lo, hi = p.min(0) - 0.04, p.max(0) + 0.04
    return (lo + hi) / 2, float((hi - lo).max() / 2)


def _phase_name(rep, k: int) -> str:
    ph = int(rep.phase[k])
    return "closing" if ph == 0 else f"shake {ph}"


def _draw(ax, rep, hand, obj, k, centre, half, elev, azim):
    draw_meshes(ax, _scene(rep, hand, obj, k))
    for i, set_lim in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        set_lim(centre[i] - half, centre[i] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.view_init(elev=elev, azim=azim)
    ax.set_title(f"t = {rep.times[k]:.2f} s, {_phase_name(rep, k)}", fontsize=8)


def _frames(rep, count: int | None) -> np.ndarray:
    n = len(rep.times)
    if count is None or count >= n:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max(count, 2)).round().astype(int))


def save_strip(
    rep, hand, obj, path, frames: int = 8, cols: int = 4, elev: float = 10, azim: float = -90, size: float = 2.6
) -> Path:
    """A PNG grid of `frames` evenly spaced frames; the outcome in the title."""
    plt = pyplot()
    ks = _frames(rep, frames)
    rows = int(np.ceil(len(ks) / cols))
    fig = plt.figure(figsize=(size * cols, size * rows + 0.4))
    centre, half = _bounds(rep, hand, obj)
    for i, k in enumerate(ks):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        _draw(ax, rep, hand, obj, k, centre, half, elev, azim)
    o = rep.outcome
    fig.suptitle(f"{o.names[0]}, {int(o.shakes_survived[0])} shakes survived", fontsize=10)
    return save_figure(fig, path)


def save_gif(
    rep,
    hand,
    obj,
    path,
    frames: int | None = 60,
    fps: float = 12,
    elev: float = 10,
    azim: float = -90,
    size: float = 4.0,
) -> Path:
    """An animated GIF of `frames` evenly spaced frames (None: every recorded frame)."""
    plt = pyplot()
    centre, half = _bounds(rep, hand, obj)
    images = []
    fig = plt.figure(figsize=(size, size))
    for k in _frames(rep, frames):
        fig.clf()
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        _draw(ax, rep, hand, obj, k, centre, half, elev, azim)
        fig.canvas.draw()
        buf = np.asarray(fig.canvas.buffer_rgba())
        images.append(Image.fromarray(buf[..., :3].copy()))
    plt.close(fig)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path
