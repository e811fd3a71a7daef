"""The 3-D view (grasp6d.viz.view3d): a plan's scene from what `grasp6d plan` writes, a dataset's
grasps coloured by label, the GLB export read back, and the view served to a real headless
Chromium (the page renders the object and the hand, the replay moves, the server stops cleanly)
and the static HTML opened from a file with nothing fetched."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import socket
import threading
import time
from pathlib import Path
from typing import NoReturn

import numpy as np
import pytest
from conftest import FIXTURE_DATA

from grasp6d._internal.shipped import OBJECTS_DIR
from grasp6d.labels import LABEL_NAMES
from grasp6d.viz import view3d

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
INSTALL_CHROMIUM = "apt-get install -y chromium chromium-driver"
#: CI sets it: there a missing browser or viser fails the tests instead of skipping them
REQUIRED = os.environ.get("GRASP6D_REQUIRE_BROWSER") == "1"


def _missing(what: str) -> NoReturn:
    if REQUIRED:
        pytest.fail(f"{what} (GRASP6D_REQUIRE_BROWSER=1 asks for the browser tests)")
    pytest.skip(what)


def _need_viser() -> None:
    if importlib.util.find_spec("viser") is None:
        _missing("no viser: pip install grasp6d[view]")


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory) -> Path:
    """A real `grasp6d plan` result (the shipped model, one start, simulated)."""
    from grasp6d.cli import main

    out = tmp_path_factory.mktemp("view") / "plan.json"
    mesh = OBJECTS_DIR / "bottle.ply"
    assert main(["plan", "--object", str(mesh), "--starts", "1", "--simulate", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def scene(plan_json) -> view3d.Scene:
    return view3d.plan_scene(plan_json, shakes=3)


def test_plan_writes_what_the_view_needs(plan_json, scene):
    d = json.loads(plan_json.read_text())
    assert set(view3d.NEEDED) <= set(d) and d["hand"] == "robotiq_3f"
    assert Path(d["object"]["mesh"]).resolve() == (OBJECTS_DIR / "bottle.ply").resolve()
    names = set(scene.names())
    expected = {
        "object/mesh",
        "start/palm",
        "start/fingers",
        "plan/palm",
        "plan/fingers",
        "path/line",
        "replay/object/mesh",
    }
    assert expected <= names
    # the path runs from the start's palm to the plan's, one segment per iteration
    path = next(x for x in scene.lines if x.name == "path/line")
    assert len(path.segments) == len(d["trajectory"]) - 1 == len(scene.scores) - 1
    np.testing.assert_allclose(path.segments[-1, 1], np.asarray(d["pose_object"])[:3, 3], atol=1e-9)
    # the replay starts with the hand at the plan and is the grasp `simulate` labels
    rep = scene.replay
    assert rep is not None and len(rep) > 10 and rep.outcome.split(",")[0] in LABEL_NAMES
    np.testing.assert_allclose(rep.object[0], np.eye(4), atol=1e-6)
    plan_palm = next(p for p in scene.parts if p.name == "plan/palm")
    palm_link = rep.shapes[0][1]
    moved = palm_link.vertices @ rep.links[0, rep.shapes[0][0]][:3, :3].T + rep.links[0, rep.shapes[0][0]][:3, 3]
    assert np.abs(moved.min(0) - plan_palm.vertices.min(0)).max() < 2e-3  # the same palm box, where the plan is


def test_a_result_without_the_view_keys_is_refused_with_what_to_do(tmp_path):
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"g": [0] * 6, "pose_object": np.eye(4).tolist()}))
    with pytest.raises(ValueError, match="lacks object, camera_in_object, start, trajectory: write it again"):
        view3d.plan_scene(old)


def test_the_glb_loads_back_with_the_scene(scene, tmp_path):
    import trimesh

    glb = trimesh.load(view3d.save_glb(scene, tmp_path / "plan.glb"))
    names = set(glb.geometry)
    assert {"object/mesh", "start/palm", "plan/fingers", "path/line"} <= names
    closed = sorted(n for n in names if n.startswith("replay/closed/"))
    assert len(closed) == len(scene.replay.shapes)
    obj = glb.geometry["object/mesh"]
    src = next(p for p in scene.parts if p.name == "object/mesh")
    assert len(obj.faces) == len(src.faces)
    np.testing.assert_allclose(obj.bounds, [src.vertices.min(0), src.vertices.max(0)], atol=1e-6)
    assert tuple(obj.visual.vertex_colors[0][:3]) == view3d.OBJECT_RGB


def test_a_dataset_scene_colours_each_grasp_by_its_label():
    from grasp6d.dataset.reader import DatasetFolder

    data = DatasetFolder(FIXTURE_DATA)
    s = view3d.dataset_scene(data, 0, replay=False)
    labels = np.asarray(data.labels(0))
    lines = s.lines[0]
    assert len(lines.segments) == 2 * len(labels)  # the approach and the bar of each grasp
    for k, name in enumerate(LABEL_NAMES):
        rgb = np.array(view3d.LABEL_RGB[name])
        assert (lines.colors[: len(labels), 0] == rgb).all(1).sum() == (labels == k).sum()
    robust = LABEL_NAMES.index("robust")
    assert labels[int(np.flatnonzero(labels == robust)[0])] == robust and "robust" in s.labels[0].text


# --- in a real browser --------------------------------------------------------------------------
def _browser(profile: Path):
    """Headless Chromium (Debian's) through selenium, software WebGL, its profile in `profile` (a
    folder pytest removes: left to itself, Chromium leaves one in /tmp at every start)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _missing("no selenium: pip install grasp6d[test]")
    if CHROMIUM is None or CHROMEDRIVER is None:
        _missing(f"no Chromium here: {INSTALL_CHROMIUM}")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--use-gl=angle",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--window-size=900,700",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(arg)
    return webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))


@pytest.fixture(scope="module")
def chromium(tmp_path_factory):
    _need_viser()
    driver = _browser(tmp_path_factory.mktemp("chromium-profile"))
    yield driver
    driver.quit()


@pytest.fixture
def browser(chromium):
    """The browser, left on a blank page after the test (a WebGL page renders on, in software,
    taking the CPU from the tests after it)."""
    yield chromium
    chromium.get("about:blank")


def _screenshot(driver) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    return np.asarray(Image.open(BytesIO(driver.get_screenshot_as_png())).convert("RGB")).astype(int)


def _middle(img: np.ndarray) -> np.ndarray:
    """The middle of a screenshot (not the panel's corner), where the view frames the scene."""
    h, w, _ = img.shape
    return img[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]


def _orange(img: np.ndarray) -> int:
    """Pixels of the object's orange (whatever the shading) in the middle of the picture."""
    c = _middle(img)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    return int(((r > 120) & (r - b > 90) & (g > 0.35 * r) & (g < 0.8 * r)).sum())


def _blue(img: np.ndarray) -> int:
    """Pixels of the fingers' blue in the middle of the picture."""
    c = _middle(img)
    return int(((c[..., 2] - c[..., 0] > 90) & (c[..., 2] > 150)).sum())


def _until(predicate, timeout: float = 20.0, every: float = 0.25) -> bool:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            return False
        time.sleep(every)
    return True


def _shot_until(driver, predicate, timeout: float = 60.0) -> tuple[bool, np.ndarray]:
    """Screenshots until one satisfies `predicate`: (whether one did, the last). A renderer busy
    past the driver's own limit (software GL on a loaded machine) is a screenshot not yet taken."""
    from selenium.common.exceptions import TimeoutException

    shots: list[np.ndarray] = []

    def one() -> bool:
        try:
            shots.append(_screenshot(driver))
        except TimeoutException:
            return False
        return predicate(shots[-1])

    ok = _until(one, timeout)
    assert shots, f"no screenshot in {timeout} s: the renderer never answered"
    return ok, shots[-1]


def test_the_view_renders_in_headless_chromium_and_stops_cleanly(scene, browser):
    threads = set(threading.enumerate())
    view = view3d.ViewServer(scene, port=0, environment=False)  # HDR lighting: seconds in software
    port = view.port
    try:
        for name in scene.names():  # every node of the scene is on the server
            assert view.nodes[name].name == f"/{name}"
        browser.get(view.url)
        assert _until(lambda: view.clients() == 1), "the page never connected"
        ok, shot = _shot_until(browser, lambda s: _orange(s) > 500)
        assert ok, "the object never appeared in the page"
        assert shot.std() > 10 and len(np.unique(shot.reshape(-1, 3), axis=0)) > 50  # not blank, not one colour
        page = browser.find_element("tag name", "body").text
        assert "frame" in page and "shakes survived" in page  # the replay's slider and its outcome
        # the replay moves its nodes to the recorded poses
        rep = scene.replay
        view.show_frame(len(rep) - 1)
        np.testing.assert_allclose(view.nodes["replay/object"].position, rep.object[-1][:3, 3], atol=1e-6)
        link = rep.shapes[0][0]
        np.testing.assert_allclose(view.nodes[f"replay/link_{link}"].position, rep.links[-1, link][:3, 3], atol=1e-6)
        assert view.caption.value == rep.caption(len(rep) - 1)
        # the orange is the object and the blue the hand: hidden, they leave the page
        blue = _blue(shot)
        for layer in ("object", "start", "plan", "replay"):
            view.nodes[layer].visible = False
        ok, hidden = _shot_until(browser, lambda s: _orange(s) < 50 and _blue(s) < blue - 100)
        assert ok, (
            f"hiding the object and the hand left {_orange(hidden)} orange and {_blue(hidden)} of {blue} blue pixels"
        )
    finally:
        view.stop()
    with pytest.raises(ConnectionRefusedError):  # nothing listens on the port any more
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
    with socket.socket() as s:  # and it can be listened on again
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen()
    assert _until(lambda: set(threading.enumerate()) <= threads, timeout=5), set(threading.enumerate()) - threads


def test_the_static_html_renders_from_a_file_fetching_nothing(scene, browser, tmp_path):
    page = view3d.save_html(scene, tmp_path / "plan.html", frames=20, environment=False)
    browser.get(page.as_uri())
    ok, _ = _shot_until(browser, lambda s: _orange(s) > 500)
    assert ok, "the object never appeared in the static page"
    fetched = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert all(u.split(":")[0] in ("file", "data", "blob") for u in fetched), fetched


def test_wxyz_is_the_rotation():
    from scipy.spatial.transform import Rotation

    R = Rotation.random(64, random_state=0).as_matrix()
    R[0], R[1] = np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])  # half turns: a zero trace
    for m in R:
        w, x, y, z = view3d.wxyz(m)
        np.testing.assert_allclose(Rotation.from_quat([x, y, z, w]).as_matrix(), m, atol=1e-12)


def test_grasp6d_view_prints_its_address_and_stops_on_ctrl_c(plan_json):
    import signal
    import subprocess
    import sys
    import urllib.request

    _need_viser()
    # `grasp6d view`, with Ctrl-C as from a terminal: a shell without job control starts background
    # commands with SIGINT ignored, and a Python started so never raises KeyboardInterrupt
    run = "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); from grasp6d.cli import main"
    cmd = [sys.executable, "-c", run + "; sys.exit(main(sys.argv[1:]))"]
    cmd += ["view", str(plan_json), "--port", "0", "--no-replay"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("view: http://localhost:"), (line, p.stderr.read() if p.poll() is not None else "")
        url = line.split()[1]
        with urllib.request.urlopen(url, timeout=10) as r:  # the page viser serves
            assert r.status == 200 and b"<html" in r.read(2000).lower()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert "stopping the view" in out and "Traceback" not in err
