"""Pictures, headless (matplotlib's Agg backend): the hand and object in 3-D, depth images, a
training sample, a planning result.

Meshes are drawn as shaded triangle collections; good enough to see where a grasp sits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from ..geometry.depth import project

# matplotlib is imported when a picture is drawn (`pyplot`): it takes about two seconds to import,
# and the commands that draw nothing never need it.


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib  # cost: see the module's imports

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # cost: see the module's imports

    return plt


def save_figure(fig, path, dpi: float | None = None) -> Path:
    """Lays out, writes (creating folders) and closes a figure; returns its path."""
    plt = pyplot()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, **({} if dpi is None else {"dpi": dpi}))
    plt.close(fig)
    return path


def draw_meshes(ax, meshes, light=(0.3, -0.5, 0.8)) -> None:
    """Adds [(trimesh.Trimesh, rgb, alpha), ...] to a 3-D axis as ONE collection (so matplotlib
    depth-sorts faces across meshes), Lambert-shaded from the direction `light`; rgb None takes
    the mesh's own face colours (`Hand.mesh`: grey palm, blue fingers)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # cost: see the module's imports

    light = np.asarray(light, dtype=float) / np.linalg.norm(light)
    tris, colors = [], []
    for mesh, color, alpha in meshes:
        shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
        base = mesh.visual.face_colors[:, :3] / 255.0 if color is None else np.asarray(color[:3], dtype=float)[None]
        rgb = np.clip(base * shade[:, None], 0, 1)
        tris.append(mesh.vertices[mesh.faces])
        colors.append(np.c_[rgb, np.full(len(rgb), alpha)])
    ax.add_collection3d(Poly3DCollection(np.concatenate(tris), facecolors=np.concatenate(colors), edgecolors="none"))


def _frame(ax, points, margin: float = 0.01) -> None:
    lo, hi = points.min(0) - margin, points.max(0) + margin
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()


def draw_grasp(ax, hand, obj, pose, q=None, title: str | None = None, elev: float = 25, azim: float = -60) -> None:
    """The object (orange) and the hand (grey palm, blue fingers) at `pose` on a 3-D axis."""
    hm = hand.mesh(pose=pose, q=q)
    draw_meshes(ax, [(obj.mesh, (0.95, 0.6, 0.2), 1.0), (hm, (0.35, 0.5, 0.85), 0.9)])
    _frame(ax, np.vstack([obj.mesh.vertices, hm.vertices]))
    ax.view_init(elev=elev, azim=azim)
    if title:
        ax.set_title(title, fontsize=9)


def hands_figure(hands, path, fractions=(0.0, 0.5, 1.0)) -> Path:
    """Writes a PNG: each hand (a row) closing in free space, at each fraction of its command
    (columns), the approach axis up."""
    plt = pyplot()
    fig = plt.figure(figsize=(3.2 * len(fractions), 3.2 * len(hands)), dpi=100)
    for r, hand in enumerate(hands):
        for c, f in enumerate(fractions):
            ax = fig.add_subplot(len(hands), len(fractions), r * len(fractions) + c + 1, projection="3d")
            hm = hand.mesh(command=f * hand.command_max)
            draw_meshes(ax, [(hm, None, 1.0)])
            _frame(ax, hm.vertices)
            ax.view_init(elev=15, azim=-70)
            ax.set_title(f"{hand.name}, command {f:.0%}", fontsize=9)
    return save_figure(fig, path)


def closed_joint_angles(hand, result, i: int) -> np.ndarray:
    """The joint angles of grasp `i` of a `simulate` result after closing: each finger's joints
    as the simulation left them, the others (a posture, fixed frames) as the open hand has them."""
    q = np.array(hand.joint_angles(0.0), dtype=float)
    for f, joints in enumerate(hand.finger_joints):
        q[joints] = result.finger_angles[i, f, : len(joints)]
    return q


def closed_grasps_figure(panels, path, cols: int = 2) -> Path:
    """Writes a PNG: for each panel `(hand, obj, result, i, title, (elev, azim))`, grasp `i` of
    the `simulate` result as it closed (the hand's joint angles and the object's pose after
    closing), the approach axis up, the hand half transparent so that the object shows."""
    plt = pyplot()
    cols = min(cols, len(panels))
    rows = int(np.ceil(len(panels) / cols))
    fig = plt.figure(figsize=(4 * cols, 4 * rows), dpi=100)
    for k, (hand, obj, result, i, title, (elev, azim)) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        om = obj.mesh.copy()
        om.apply_transform(result.object_after_closing[i])  # in the hand's frame
        hm = hand.mesh(q=closed_joint_angles(hand, result, i))
        draw_meshes(ax, [(om, (0.95, 0.6, 0.2), 1.0), (hm, (0.35, 0.5, 0.85), 0.55)])
        _frame(ax, np.vstack([om.vertices, hm.vertices]))
        ax.view_init(elev=elev, azim=azim)
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path)


def draw_depth(ax, depth, title: str | None = None, background: float | None = None) -> None:
    """A depth image (metres) with a colour bar; `background` pixels are shown white."""
    img = np.ma.masked_where(depth == background, depth) if background is not None else depth
    plt = pyplot()
    cmap = plt.get_cmap("viridis_r").with_extremes(bad="white")
    lo, hi = float(np.min(img)), float(np.max(img))
    if hi - lo < 0.01:  # a flat view (the top of a cylinder): a 1 cm colour range, not float noise
        lo, hi = (lo + hi) / 2 - 0.005, (lo + hi) / 2 + 0.005
    im = ax.imshow(img, cmap=cmap, interpolation="nearest", vmin=lo, vmax=hi)
    cb = ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="depth (m)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


def grasps_figure(hand, obj, poses, path, depth=None, background=None, titles=None, q=None, cols: int = 3) -> Path:
    """Writes a PNG: the hand at each pose on the object, and the depth image if given."""
    plt = pyplot()
    k = len(poses) + (depth is not None)
    cols = min(cols, k)
    rows = int(np.ceil(k / cols))
    fig = plt.figure(figsize=(4 * cols, 4 * rows), dpi=100)
    for i, P in enumerate(poses):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        draw_grasp(ax, hand, obj, P, q=q, title=titles[i] if titles else None)
    if depth is not None:
        draw_depth(fig.add_subplot(rows, cols, k), depth, "top-down depth image", background)
    return save_figure(fig, path)


def draw_grasp_on_depth(
    ax, depth, camera, hand, grasp_world, background=None, title=None, color="red", image: bool = True
) -> None:
    """A depth image with the hand's box outlines (at `grasp_world`, the hand pose in the world
    frame of the image) projected onto it (`image=False`: only the outlines, on an axis that
    already shows the image)."""
    if image:
        draw_depth(ax, depth, title, background)
    poses, half, _ = hand.boxes(pose=grasp_world)
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    for T, h in zip(poses, half, strict=True):
        c = (T[:3, :3] @ (s * h).T).T + T[:3, 3]
        uv = project(camera, c)
        for a, b in edges:
            ax.plot(uv[[a, b], 0], uv[[a, b], 1], color=color, lw=0.6)
    H, W = depth.shape
    ax.set_xlim(-0.5, W - 0.5)
    ax.set_ylim(H - 0.5, -0.5)


def sample_figure(data, i: int, image: int, grasp: int, path) -> Path:
    """A training sample as a person would check it: the depth image with the grasp drawn on it,
    beside a 3-D rendering of hand and object in the same (rotated) frame (`data`: a
    grasp6d.dataset.DatasetFolder)."""
    plt = pyplot()
    hand = data.hand()
    obj = data.mesh(i)
    R = np.eye(4)
    R[:3, :3] = data.rotations(i)[image]
    G = R @ data.poses(i)[grasp]
    label = data.label_names[int(data.labels(i)[grasp])]
    fig = plt.figure(figsize=(10, 4.6), dpi=100)
    ax = fig.add_subplot(1, 2, 1)
    cam = data.camera
    draw_grasp_on_depth(
        ax, data.depth(i, image), cam, hand, G, cam.background, f"image {image}, grasp {grasp} ({label})"
    )
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    import trimesh  # cost: about two seconds to import, for this picture only

    rotated = trimesh.Trimesh(obj.vertices @ R[:3, :3].T, obj.faces, process=False)
    hm = hand.mesh(pose=G)
    draw_meshes(ax3, [(rotated, (0.95, 0.6, 0.2), 1.0), (hm, (0.35, 0.5, 0.85), 0.9)])
    _frame(ax3, np.vstack([rotated.vertices, hm.vertices]))
    ax3.view_init(elev=90, azim=-90)  # looking down -z with x right, as the camera
    ax3.set_title(f"{data.objects[i]['name']}: hand and object seen from above", fontsize=9)
    return save_figure(fig, path)


def plan_figure(planner, result, path) -> Path:
    """The depth image with the planned hand's outline on it, the hand before and after on the
    object, and the score along the optimisation (`planner`: a grasp6d.planning.Planner)."""
    plt = pyplot()
    fig = plt.figure(figsize=(16, 4), dpi=100)
    world = planner.object_pose
    ax = fig.add_subplot(1, 4, 1)
    depth, bg = planner.depth[0, 0].numpy(), planner.camera.background
    start = planner.pose_object(result.start)
    draw_grasp_on_depth(
        ax,
        depth,
        planner.camera,
        planner.hand,
        world @ start,
        bg,
        "depth image: start (grey), planned (red)",
        color="0.5",
    )
    draw_grasp_on_depth(ax, depth, planner.camera, planner.hand, world @ result.pose_object, color="red", image=False)
    for k, (P, title) in enumerate(
        [
            (start, f"start: score {result.start_score:.2f}"),
            (result.pose_object, f"planned: score {result.score:.2f}, d = {1000 * result.distance:.1f} mm"),
        ]
    ):
        draw_grasp(fig.add_subplot(1, 4, k + 2, projection="3d"), planner.hand, planner.obj, P, title=title)
    ax = fig.add_subplot(1, 4, 4)
    s = [t[1] for t in result.trajectory]
    ax.plot(s, marker=".", label=planner.config.score_name)
    if planner.config.barrier:
        a, e = planner.config.alpha, planner.config.eps
        ax.plot([t[1] - a / max(e + t[2], 1e-12) for t in result.trajectory], marker=".", label="objective f")
        ax.set_ylim(min(*s, -10), max(s) + 1)
    ax.set_xlabel("iteration")
    ax.legend()
    ax.set_title(f"{planner.config.method}: {result.iterations} iterations, {1000 * result.seconds:.0f} ms", fontsize=9)
    return save_figure(fig, path)


def project_frame(intrinsics, points) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) of camera-frame points (n, 3) through a frame's pinhole
    intrinsics (u = fx x / z + cx, v = fy y / z + cy), and which points lie in front of it."""
    p = np.asarray(points, dtype=np.float64)
    front = p[:, 2] > 1e-6
    z = np.where(front, p[:, 2], 1.0)
    uv = np.column_stack([intrinsics.fx * p[:, 0] / z + intrinsics.cx, intrinsics.fy * p[:, 1] / z + intrinsics.cy])
    return uv, front


def silhouette(mesh, intrinsics) -> np.ndarray:
    """(H, W) bool: the pixels a camera-frame trimesh covers in a frame (its triangles in front of
    the camera filled; the exact outline, not a convex hull, so open fingers stay apart)."""
    uv, front = project_frame(intrinsics, mesh.vertices)
    im = Image.new("1", (intrinsics.width, intrinsics.height), 0)
    draw = ImageDraw.Draw(im)
    for face in mesh.faces:
        if front[face].all():
            draw.polygon([tuple(x) for x in uv[face]], fill=1, outline=1)
    return np.array(im, dtype=bool)


def draw_frame_plan(ax, frame_plan) -> None:
    """The frame's depth (metres; NaN holes white) with the segmented object's outline (orange)
    and the planned hand's silhouette (translucent red) projected into it."""
    plt = pyplot()
    depth, intrinsics = frame_plan.frame.depth, frame_plan.frame.intrinsics
    depth = np.ma.masked_where(~np.isfinite(depth) | (depth <= 0), depth)
    K = intrinsics
    im = ax.imshow(depth, cmap=plt.get_cmap("viridis_r").with_extremes(bad="white"), interpolation="nearest")
    cb = ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="depth (m)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    ax.contour(
        frame_plan.observation.segmentation.mask.astype(np.float32), levels=[0.5], colors="orange", linewidths=1.0
    )
    hand = silhouette(frame_plan.planner.hand.mesh(pose=frame_plan.pose_camera), K)
    overlay = np.zeros((*hand.shape, 4))
    overlay[hand] = (1.0, 0.0, 0.0, 0.45)
    ax.imshow(overlay, interpolation="nearest")
    if hand.any():
        ax.contour(hand.astype(np.float32), levels=[0.5], colors="red", linewidths=0.8)
    ax.set_xlim(-0.5, K.width - 0.5)
    ax.set_ylim(K.height - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    x, y, z = 1000 * frame_plan.pose_camera[:3, 3]
    ax.set_title(
        f"frame: object (orange), planned hand (red)\nP(robust) {frame_plan.probability:.2f}, "
        f"hand at ({x:.0f}, {y:.0f}, {z:.0f}) mm in the camera frame",
        fontsize=9,
    )


def frame_plan_figure(frame_plan, path) -> Path:
    """Writes a PNG of a grasp planned from one frame (`frame_plan`: a
    grasp6d.planning.frame.FramePlan): the
    frame with the object's outline and the hand's silhouette, the model's top-down view of the
    observed solid with the hand's outline, and the hand on the observed solid in 3-D."""
    plt = pyplot()
    fig = plt.figure(figsize=(16, 4.6), dpi=100)
    draw_frame_plan(fig.add_subplot(1, 3, 1), frame_plan)
    planner, result = frame_plan.planner, frame_plan.result
    draw_grasp_on_depth(
        fig.add_subplot(1, 3, 2),
        planner.depth[0, 0].numpy(),
        planner.camera,
        planner.hand,
        planner.object_pose @ result.pose_object,
        planner.camera.background,
        f"the model's view of the observed solid: planned hand\nscore {result.score:.2f}, "
        f"d = {1000 * result.distance:.1f} mm",
        color="red",
    )
    v = frame_plan.verified
    labels = "not verified" if v is None else f"verified: {', '.join(v.labels)}; kept plan {v.chosen + 1}"
    draw_grasp(
        fig.add_subplot(1, 3, 3, projection="3d"),
        planner.hand,
        frame_plan.observation.obj,
        result.pose_object,
        title=f"the hand on the observed solid\n{labels}",
    )
    return save_figure(fig, path)
