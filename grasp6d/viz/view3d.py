"""An interactive 3-D view of grasps in the browser (viser), and the same scene exported to share
(a GLB, or a self-contained HTML page that needs no server and no internet).

A `Scene` is plain geometry in the object frame: the object, the hand at its start and at its
plan, the optimiser's path (the palm's positions, coloured by score), a dataset's grasps coloured
by label, and a replay of the simulated close and shakes. It is built from what `grasp6d plan`
writes (`plan_scene`) or from a dataset (`dataset_scene`), then served or exported:

    scene = plan_scene("plan.json")
    with ViewServer(scene, port=8080) as view:
        print(view.url)
        view.wait()                    # until Ctrl-C
    save_glb(scene, "plan.glb")
    save_html(scene, "plan.html")

viser is an optional extra (`pip install grasp6d[view]`); only serving and the HTML need it.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._internal.io import relative_to
from ..geometry.hand import Hand, shape_mesh
from ..labels import LABEL_NAMES
from ..objects.mesh import Object
from ..poses import decode
from ..simulation import replay as simulate_replay
from .animation import link_shapes

# trimesh is imported where meshes are built (about two seconds to import), viser where a scene is
# served (`_viser`).

OBJECT_RGB = (242, 140, 51)
PALM_RGB = (140, 140, 155)
FINGER_RGB = (64, 115, 217)
START_OPACITY = 0.35
#: a label's colour (LABEL_NAMES order: failed, robust, loose, invalid)
LABEL_RGB = {"failed": (215, 48, 39), "robust": (40, 160, 70), "loose": (235, 175, 20), "invalid": (130, 130, 130)}
#: the layers of a scene, each a node of the viser scene (its checkbox) and a group of the GLB
LAYERS = ("object", "start", "plan", "path", "grasps", "replay")


def colormap(values) -> np.ndarray:
    """(n, 3) uint8 viridis colours of `values` (low dark blue, high yellow), scaled from their
    minimum to their maximum."""
    from matplotlib import colormaps  # cost: matplotlib's colour maps, only for a path's colours

    v = np.asarray(values, dtype=float)
    lo, hi = (float(v.min()), float(v.max())) if len(v) else (0.0, 1.0)
    t = (v - lo) / (hi - lo) if hi > lo else np.full_like(v, 0.5)
    return np.round(255 * colormaps["viridis"](t)[:, :3]).astype(np.uint8)


@dataclass
class Part:
    """One coloured triangle mesh, a node of the scene (`name`: "layer/part")."""

    name: str
    vertices: np.ndarray  #: (V, 3) float
    faces: np.ndarray  #: (F, 3) int
    color: tuple[int, int, int]
    opacity: float = 1.0


@dataclass
class Lines:
    """Line segments (`segments` (N, 2, 3)) with a colour per end (`colors` (N, 2, 3) uint8)."""

    name: str
    segments: np.ndarray
    colors: np.ndarray
    width: float = 0.002  #: metres


@dataclass
class Label:
    """A text at a point."""

    name: str
    text: str
    position: np.ndarray


@dataclass
class Frames:
    """A replay: rigid shapes (in their link's frame, or the object's) moved by recorded poses."""

    times: np.ndarray  #: (T,) s
    phase: np.ndarray  #: (T,) 0 closing, i during shake i
    links: np.ndarray  #: (T, L, 4, 4) link poses
    object: np.ndarray  #: (T, 4, 4) object poses
    shapes: list[tuple[int, Part]]  #: (link index, the shape in the link's frame)
    object_part: Part  #: the object in its own frame
    outcome: str  #: the grasp's label and the shakes it survived

    def __len__(self) -> int:
        return len(self.times)

    def caption(self, k: int) -> str:
        """Frame `k`'s time and phase, as the slider shows them."""
        ph = int(self.phase[k])
        return f"t = {self.times[k]:.2f} s, {'closing' if ph == 0 else f'shake {ph}'}"

    def closed(self) -> int:
        """The frame at the end of the closing (the last of phase 0)."""
        closing = np.flatnonzero(self.phase == 0)
        return int(closing[-1]) if len(closing) else 0


@dataclass
class Scene:
    """What the view shows, in the object frame (metres, +z up as the model's camera sees it)."""

    title: str
    parts: list[Part] = field(default_factory=list)
    lines: list[Lines] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)
    replay: Frames | None = None
    scores: np.ndarray | None = None  #: the score at each iterate of the path
    score_name: str = "score"
    notes: list[str] = field(default_factory=list)  #: lines of the summary

    def names(self) -> list[str]:
        """Every mesh's, line's and label's name ("layer/part"; the replay's "replay/object/mesh"
        and "replay/link_<i>/shape_<j>", under the frames "replay/object" and "replay/link_<i>")."""
        out = [p.name for p in self.parts] + [x.name for x in self.lines] + [x.name for x in self.labels]
        if self.replay is not None:
            out += [self.replay.object_part.name] + [p.name for _, p in self.replay.shapes]
        return out

    def bounds(self) -> np.ndarray:
        """(2, 3) bounds of the meshes (the object and the hands: what the view frames)."""
        pts = [p.vertices for p in self.parts] or [x.segments.reshape(-1, 3) for x in self.lines]
        p = np.vstack(pts) if pts else np.zeros((1, 3))
        return np.stack([p.min(0), p.max(0)])


# --- building scenes ----------------------------------------------------------------------------
def hand_parts(hand: Hand, pose: np.ndarray, layer: str, q=None, opacity: float = 1.0) -> list[Part]:
    """The hand's collision shapes at `pose` (object frame) and joint angles `q` (default open) as
    two parts, "<layer>/palm" (grey) and "<layer>/fingers" (blue)."""
    poses, half, links = hand.boxes(q, pose)
    moving = {link for links in hand.core.finger_links for link in links}
    groups: dict[str, list] = {"palm": [], "fingers": []}
    shapes = zip(poses, half, links, hand.core.shape_kinds, hand.core.shape_hulls, strict=True)
    for T, h, link, kind, hull in shapes:
        groups["fingers" if link in moving else "palm"].append(shape_mesh(kind, h, T, hull))
    out = []
    for key, meshes in groups.items():
        if meshes:
            v, f = _concatenate(meshes)
            out.append(Part(f"{layer}/{key}", v, f, FINGER_RGB if key == "fingers" else PALM_RGB, opacity))
    return out


def _concatenate(meshes) -> tuple[np.ndarray, np.ndarray]:
    verts, faces, n = [], [], 0
    for m in meshes:
        verts.append(np.asarray(m.vertices))
        faces.append(np.asarray(m.faces) + n)
        n += len(m.vertices)
    return np.vstack(verts), np.vstack(faces)


def object_part(obj: Object, name: str = "object/mesh") -> Part:
    """The object (orange) in its own frame."""
    return Part(name, np.asarray(obj.vertices, dtype=float), np.asarray(obj.faces), OBJECT_RGB)


def path_lines(positions: np.ndarray, scores: np.ndarray, name: str = "path/line") -> Lines:
    """The polyline through `positions` (n, 3), each end coloured by its iterate's score."""
    colors = colormap(scores)
    segments = np.stack([positions[:-1], positions[1:]], axis=1)
    return Lines(name, segments, np.stack([colors[:-1], colors[1:]], axis=1), width=0.0025)


def grasp_lines(hand: Hand, poses: np.ndarray, labels, name: str = "grasps/lines") -> Lines:
    """Each grasp as a glyph coloured by its label: a line from the palm to the grasp centre (the
    approach) and a bar across the palm along the hand's x."""
    centre = hand.grasp_center()
    bar = 0.25 * hand.radius
    local = np.array([[0, 0, 0], centre, [-bar, 0, 0], [bar, 0, 0]], dtype=float)
    p = np.einsum("nij,kj->nki", poses[:, :3, :3], local) + poses[:, None, :3, 3]
    segments = np.concatenate([p[:, [0, 1]], p[:, [2, 3]]])
    rgb = np.array([LABEL_RGB[LABEL_NAMES[int(i)]] for i in labels], dtype=np.uint8).reshape(-1, 3)
    colors = np.repeat(np.concatenate([rgb, rgb])[:, None], 2, axis=1)
    return Lines(name, segments, colors, width=0.001)


def replay_frames(hand: Hand, obj: Object, pose: np.ndarray, shakes: int = 10, seed: int = 0, index: int = 0) -> Frames:
    """The simulated close and shakes of the grasp at `pose` (object frame), as `simulate` labels
    it with this seed and index (`grasp6d.simulation.replay`)."""
    rep = simulate_replay(hand, obj, pose, shakes=shakes, seed=seed, index=index)
    shapes = []
    moving = {link for links in hand.core.finger_links for link in links}
    for j, (link, in_link, half, kind, hull) in enumerate(link_shapes(hand)):
        m = shape_mesh(kind, half, in_link, hull)
        color = FINGER_RGB if link in moving else PALM_RGB
        shapes.append((link, Part(f"replay/link_{link}/shape_{j}", np.asarray(m.vertices), np.asarray(m.faces), color)))
    o = rep.outcome
    return Frames(
        times=np.asarray(rep.times),
        phase=np.asarray(rep.phase),
        links=np.asarray(rep.links),
        object=np.asarray(rep.object),
        shapes=shapes,
        object_part=object_part(obj, "replay/object/mesh"),
        outcome=f"{o.names[0]}, {int(o.shakes_survived[0])} of {shakes} shakes survived",
    )


def hand_entry(hand: Hand) -> str | dict:
    """The hand as a result records it for the view: a shipped hand's name, else its record."""
    if hand.name in Hand.names() and hand.same_as(Hand.shipped(hand.name)):
        return hand.name
    return hand.record()


def hand_of_entry(entry: str | dict | None) -> Hand:
    """The hand of `hand_entry` (None: the default)."""
    return Hand.from_record(entry) if isinstance(entry, dict) else Hand.resolve(entry)


def plan_view_record(planner, mesh: Path, scale: float, result: Path, seed: int) -> dict:
    """What a plan result adds so that `plan_scene` can draw it: the mesh (its path relative to
    the result's folder where it lies in it, else absolute) and scale, the hand, the camera frame
    in the object frame (the path's poses g are in the camera frame), the score's name and the
    seed of the simulation."""
    mesh, folder = Path(mesh).resolve(), Path(result).resolve().parent
    return {
        "object": {
            "mesh": relative_to(mesh, folder) if mesh.is_relative_to(folder) else str(mesh),
            "scale": float(scale),
        },
        "hand": hand_entry(planner.hand),
        "camera_in_object": np.asarray(planner.camera_in_object).tolist(),
        "score_name": planner.config.score_name,
        "seed": int(seed),
    }


#: the keys of a plan result that the view needs, and what writes them
NEEDED = ("object", "camera_in_object", "start", "pose_object", "trajectory")


def plan_scene(path, replay: bool = True, shakes: int = 10) -> Scene:
    """The scene of a `grasp6d plan --object` result JSON: the object, the hand at the start and
    at the plan, the path coloured by score, and (with `replay`) the planned grasp simulated."""
    path = Path(path)
    d = json.loads(path.read_text())
    if not isinstance(d, dict):
        raise ValueError(f"{path}: not a plan result (a JSON object)")
    if "plan" in d and "plane_camera" in d:
        raise ValueError(f"{path}: a plan from a depth frame; the 3-D view draws plans on a mesh (plan --object)")
    missing = [k for k in NEEDED if k not in d]
    if missing:
        raise ValueError(
            f"{path}: the result lacks {', '.join(missing)}: write it again with `grasp6d plan --object MESH --out "
            f"{path.name}` (results of grasp6d 0.2.0 and later hold what the view needs)"
        )
    mesh = Path(d["object"]["mesh"])
    obj = Object.load(mesh if mesh.is_absolute() else path.parent / mesh, scale=d["object"].get("scale", 1.0))
    hand = hand_of_entry(d.get("hand"))
    C = np.asarray(d["camera_in_object"], dtype=float)
    start = C @ decode(np.asarray(d["start"], dtype=float))
    plan = np.asarray(d["pose_object"], dtype=float)
    traj = d["trajectory"] or [{"g": d["start"], "score": d.get("start_score", 0.0)}]
    poses = C @ decode(np.array([t["g"] for t in traj], dtype=float))
    scores = np.array([t["score"] for t in traj], dtype=float)
    name = d.get("score_name", "score")
    scene = Scene(f"{obj.name}: a planned grasp", score_name=name, scores=scores)
    scene.parts = [
        object_part(obj),
        *hand_parts(hand, start, "start", opacity=START_OPACITY),
        *hand_parts(hand, plan, "plan"),
    ]
    positions = poses[:, :3, 3]
    if len(positions) > 1:
        scene.lines.append(path_lines(positions, scores))
    lift = np.array([0, 0, 0.3 * hand.radius])
    scene.labels = [
        Label("start/label", f"start: {d.get('start_score', scores[0]):.2f}", start[:3, 3] + lift),
        Label("plan/label", f"plan: {d.get('score', scores[-1]):.2f}", plan[:3, 3] + lift),
    ]
    scene.notes = [
        f"**{obj.name}**, hand {hand.name}",
        f"{name}: {d.get('start_score', scores[0]):.2f} at the start, {d.get('score', scores[-1]):.2f} planned "
        f"({len(traj) - 1} iterations), distance {1000 * d.get('distance', float('nan')):.1f} mm",
    ]
    if "simulated" in d:
        scene.notes.append(f"simulated: {d['simulated']['label']}")
    if replay:
        scene.replay = replay_frames(hand, obj, plan, shakes=shakes, seed=d.get("seed", 0))
        scene.notes.append(f"replay: {scene.replay.outcome}")
    return scene


def dataset_scene(data, i: int, grasp: int | None = None, replay: bool = True, shakes: int = 10) -> Scene:
    """The scene of object `i` of a dataset (a grasp6d.dataset.DatasetFolder): its qualified grasps
    coloured by label, the hand at grasp `grasp` (default the first robust one) and its replay."""
    hand, obj = data.hand(), data.mesh(i)
    poses, labels = data.poses(i), np.asarray(data.labels(i))
    if grasp is None:
        robust = np.flatnonzero(labels == LABEL_NAMES.index("robust"))
        grasp = int(robust[0]) if len(robust) else 0
    if not 0 <= grasp < len(poses):
        raise ValueError(f"grasp {grasp} is outside the object's {len(poses)} grasps")
    scene = Scene(f"{obj.name}: {len(poses)} qualified grasps")
    scene.parts = [object_part(obj), *hand_parts(hand, poses[grasp], "plan")]
    scene.lines = [grasp_lines(hand, poses, labels)]
    counts = ", ".join(f"{n} {int((labels == k).sum())}" for k, n in enumerate(LABEL_NAMES))
    label = LABEL_NAMES[int(labels[grasp])]
    scene.labels = [Label("plan/label", f"grasp {grasp}: {label}", poses[grasp][:3, 3])]
    scene.notes = [
        f"**{obj.name}**, hand {hand.name}",
        f"grasps by label: {counts}",
        f"the hand at grasp {grasp} ({label})",
    ]
    if replay:
        scene.replay = replay_frames(hand, obj, poses[grasp], shakes=shakes)
        scene.notes.append(f"replay (seed 0): {scene.replay.outcome}")
    return scene


# --- the browser view ---------------------------------------------------------------------------
def _viser():
    """viser, the optional extra of the view."""
    try:
        import viser  # optional extra: grasp6d[view]
    except ImportError as e:
        raise ImportError("the 3-D view needs viser: pip install grasp6d[view]") from e
    return viser


def _quiet():
    """Where viser's banner and its "server stopped" go: nowhere (the view prints its own address)."""
    return contextlib.redirect_stdout(io.StringIO())


def _server(host: str, port: int):
    """A viser server on `host`:`port` (0: a free port; a taken one: the next free one)."""
    viser = _viser()
    with _quiet():
        return viser.ViserServer(host=host, port=port, verbose=False)


def wxyz(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix, viser's order (scipy's is x, y, z, w,
    as `grasp6d.poses.encode` reorders it too)."""
    from scipy.spatial.transform import Rotation  # cost: see grasp6d.poses

    return Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()[[3, 0, 1, 2]]


def _populate(server, scene: Scene, environment: bool = True) -> dict:
    """Adds the scene's nodes to a viser server; returns them by name (the layers' and the
    replay's frames too). No shadows, and with `environment` False no HDR environment lighting
    (only the default lights): each costs a software renderer (a browser without a GPU) seconds."""
    nodes: dict = {}
    add = server.scene
    add.configure_default_lights(cast_shadow=False)
    if not environment:
        add.configure_environment_map(None)

    def mesh(p: Part) -> None:
        nodes[p.name] = add.add_mesh_simple(
            f"/{p.name}",
            p.vertices.astype(np.float32),
            p.faces.astype(np.uint32),
            color=p.color,
            opacity=None if p.opacity >= 1 else p.opacity,
            cast_shadow=False,
            receive_shadow=False,
        )

    for layer in LAYERS:
        nodes[layer] = add.add_frame(f"/{layer}", show_axes=False)
    for p in scene.parts:
        mesh(p)
    for x in scene.lines:
        nodes[x.name] = add.add_line_segments(f"/{x.name}", x.segments.astype(np.float32), x.colors, thickness=x.width)
    for label in scene.labels:
        nodes[label.name] = add.add_label(f"/{label.name}", label.text, position=tuple(label.position))
    rep = scene.replay
    if rep is not None:
        nodes["replay/object"] = add.add_frame("/replay/object", show_axes=False)
        mesh(rep.object_part)
        for link in sorted({link for link, _ in rep.shapes}):
            nodes[f"replay/link_{link}"] = add.add_frame(f"/replay/link_{link}", show_axes=False)
        for _, p in rep.shapes:
            mesh(p)
    lo, hi = scene.bounds()
    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    size = float(np.ceil(4 * radius * 10) / 10)  # the grid under the object, in 10 cm steps
    add.add_grid("/grid", width=size, height=size, cell_size=0.01, section_size=0.05, position=(*centre[:2], lo[2]))
    server.initial_camera.look_at = tuple(centre)
    server.initial_camera.position = tuple(centre + 1.3 * radius * np.array([1.0, -1.2, 0.8]))
    server.initial_camera.up = (0.0, 0.0, 1.0)
    return nodes


def _pose_nodes(nodes: dict, rep: Frames, k: int) -> None:
    """Places the replay's frame nodes at recorded frame `k`."""
    for key, T in [("replay/object", rep.object[k])] + [
        (f"replay/link_{link}", rep.links[k, link]) for link in sorted({link for link, _ in rep.shapes})
    ]:
        nodes[key].wxyz = wxyz(T[:3, :3])
        nodes[key].position = T[:3, 3]


class ViewServer:
    """A scene served to the browser (viser) on `host`:`port` (0: a free port), with a panel: the
    summary, a checkbox per layer, the score along the path, and the replay's time slider and play
    button. Stop it with `stop()` or use it as a context manager. `environment`: HDR environment
    lighting (False: the default lights only, quicker in a browser without a GPU)."""

    def __init__(self, scene: Scene, host: str = "127.0.0.1", port: int = 8080, environment: bool = True):
        self.scene = scene
        self.server = _server(host, port)
        self.host, self.port = host, int(self.server.get_port())
        self._stop = threading.Event()
        self._player: threading.Thread | None = None
        self.nodes = _populate(self.server, scene, environment)
        self._panel()

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        host = "localhost" if self.host in ("0.0.0.0", "127.0.0.1", "::") else self.host
        return f"http://{host}:{self.port}"

    def _panel(self) -> None:
        gui, scene = self.server.gui, self.scene
        gui.add_markdown(f"### {scene.title}\n\n" + "\n\n".join(scene.notes))
        present = {name.split("/")[0] for name in scene.names()}
        with gui.add_folder("layers"):
            for layer in LAYERS:
                if layer in present:
                    box = gui.add_checkbox(layer, initial_value=True)
                    box.on_update(lambda _, layer=layer, box=box: setattr(self.nodes[layer], "visible", box.value))
        if scene.scores is not None and len(scene.scores) > 1:
            it = np.arange(len(scene.scores), dtype=float)
            gui.add_uplot(
                (it, scene.scores.astype(float)),
                ({"label": "iteration"}, {"label": scene.score_name, "stroke": "#3b528b", "width": 2}),
                title=f"{scene.score_name} along the path",
                aspect=1.6,
            )
        rep = scene.replay
        if rep is None:
            return
        with gui.add_folder("replay"):
            gui.add_markdown(rep.outcome)
            self.slider = gui.add_slider("frame", min=0, max=len(rep) - 1, step=1, initial_value=0)
            self.caption = gui.add_text("time", initial_value=rep.caption(0), disabled=True)
            self.playing = gui.add_checkbox("play", initial_value=False)
        self.slider.on_update(lambda _: self.show_frame(int(self.slider.value)))
        self.show_frame(0)
        self._player = threading.Thread(target=self._play, name="grasp6d-view-player", daemon=True)
        self._player.start()

    def show_frame(self, k: int) -> None:
        """Moves the replay to recorded frame `k`."""
        rep = self.scene.replay
        if rep is None:
            raise ValueError("this scene has no replay")
        k = int(np.clip(k, 0, len(rep) - 1))
        with self.server.atomic():
            _pose_nodes(self.nodes, rep, k)
        self.caption.value = rep.caption(k)
        if int(self.slider.value) != k:
            self.slider.value = k

    def _play(self) -> None:
        rep = self.scene.replay
        assert rep is not None
        dt = float(np.median(np.diff(rep.times))) if len(rep) > 1 else 0.05
        while not self._stop.wait(max(dt, 1 / 30)):
            if self.playing.value:
                self.show_frame((int(self.slider.value) + 1) % len(rep))

    def clients(self) -> int:
        """How many browsers are connected."""
        return len(self.server.get_clients())

    def wait(self) -> None:
        """Blocks until Ctrl-C (or `stop()` from another thread)."""
        try:
            while not self._stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            pass

    def stop(self) -> None:
        """Stops the player and the server (its port and threads freed)."""
        self._stop.set()
        if self._player is not None:
            self._player.join()
        with _quiet():
            self.server.stop()

    def __enter__(self) -> ViewServer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


# --- static exports -----------------------------------------------------------------------------
def _tube_meshes(lines: Lines):
    """The segments as thin cylinders coloured by their ends' mean (lines a GLB viewer shows)."""
    import trimesh  # cost: see the module's imports

    out = []
    for (a, b), (ca, cb) in zip(lines.segments, lines.colors, strict=True):
        if np.linalg.norm(b - a) < 1e-9:
            continue
        m = trimesh.creation.cylinder(radius=lines.width / 2, segment=np.stack([a, b]), sections=6)
        rgb = ((ca.astype(int) + cb.astype(int)) // 2).astype(np.uint8)
        m.visual.face_colors = np.tile([*rgb, 255], (len(m.faces), 1))
        out.append(m)
    return out


def glb_scene(scene: Scene):
    """The scene as a trimesh.Scene: a node per part ("layer/part" names), the lines as thin tubes,
    and of the replay the hand at the end of the closing ("replay/closed/...")."""
    import trimesh  # cost: see the module's imports

    out = trimesh.Scene()

    def add(name: str, mesh, rgb, opacity: float = 1.0) -> None:
        mesh.visual.face_colors = np.tile([*rgb, round(255 * opacity)], (len(mesh.faces), 1))
        out.add_geometry(mesh, node_name=name, geom_name=name)

    for p in scene.parts:
        add(p.name, trimesh.Trimesh(p.vertices, p.faces, process=False), p.color, p.opacity)
    for x in scene.lines:
        tubes = _tube_meshes(x)
        if tubes:
            out.add_geometry(trimesh.util.concatenate(tubes), node_name=x.name, geom_name=x.name)
    rep = scene.replay
    if rep is not None:
        k = rep.closed()
        for link, p in rep.shapes:
            m = trimesh.Trimesh(p.vertices, p.faces, process=False)
            m.apply_transform(rep.links[k, link])
            add(p.name.replace("replay/", "replay/closed/", 1), m, p.color)
    return out


def save_glb(scene: Scene, path) -> Path:
    """Writes the scene as a binary glTF (`glb_scene`), which any glTF viewer opens."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(glb_scene(scene).export(file_type="glb"))
    return path


def save_html(scene: Scene, path, frames: int | None = 200, environment: bool = True) -> Path:
    """Writes one self-contained HTML page of the scene (viser's client and a recording of the
    scene inlined: it opens from a file, offline), the replay played back with a timeline
    (`frames` of it evenly spaced; None: every recorded one); `environment` as `ViewServer`'s."""
    server = _server("127.0.0.1", 0)
    try:
        nodes = _populate(server, scene, environment)
        rep = scene.replay
        if rep is not None:
            _pose_nodes(nodes, rep, 0)
        recording = server.get_scene_serializer()
        if rep is not None:
            n = len(rep)
            ks = (
                np.arange(n)
                if frames is None or frames >= n
                else np.unique(np.linspace(0, n - 1, frames).round().astype(int))
            )
            for a, b in itertools.pairwise(ks):
                recording.insert_sleep(float(rep.times[int(b)] - rep.times[int(a)]))
                _pose_nodes(nodes, rep, int(b))
        html = recording.as_html()
    finally:
        with _quiet():
            server.stop()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


def serve(scene: Scene, host: str = "127.0.0.1", port: int = 8080, environment: bool = True) -> None:
    """Serves the scene until Ctrl-C, printing its address."""
    with ViewServer(scene, host, port, environment) as view:
        print(f"view: {view.url} (open it in a browser; Ctrl-C stops)", flush=True)
        view.wait()
        print("stopping the view", flush=True)
