"""The Python package against the command line: the same inputs give the same result file."""

import json
import os
import shutil
import subprocess
import signal
import threading
import time
import _thread
from pathlib import Path

import numpy as np
import pytest

import umbra

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "assets" / "demo" / "scene.toml"
MARKER_POSE = ROOT / "assets" / "samples" / "marker_pose" / "scene.toml"


def umbra_bin() -> Path:
    """The command-line binary the comparisons run (UMBRA_BIN, else the release build)."""
    candidates = [os.environ.get("UMBRA_BIN", "")]
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    candidates.append(str(Path(target) / "release" / "umbra"))
    for c in candidates:
        if c and Path(c).is_file():
            return Path(c)
    raise AssertionError(f"no umbra binary: build it (cargo build --release) or set UMBRA_BIN; tried {candidates}")


def cli_json(*args) -> dict:
    out = subprocess.run([str(umbra_bin()), *map(str, args), "--json", "-", "--quiet"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def without_seconds(result: dict) -> dict:
    r = dict(result)
    r.pop("seconds")
    return r


def test_estimate_matches_the_command_line_for_both_methods():
    assert without_seconds(umbra.estimate(DEMO)) == without_seconds(cli_json("estimate", DEMO, "--scorer", "cpu"))
    small = dict(method="thesis", m=9, n=17, r=2)
    py = umbra.estimate(DEMO, **small)
    cli = cli_json("estimate", DEMO, "--scorer", "cpu", "--method", "thesis", "--m", 9, "--n", 17, "--r", 2)
    assert without_seconds(py) == without_seconds(cli)
    assert py["method"] == "thesis" and py["params"]["m"] == 9 and py["params"]["unused"] == []


def test_a_mask_by_name_and_by_path():
    by_name = umbra.estimate(DEMO, mask="soft")
    cli = cli_json("estimate", DEMO, "--scorer", "cpu", "--mask", "soft")
    assert without_seconds(by_name) == without_seconds(cli)
    by_path = umbra.estimate(DEMO, mask=ROOT / "assets" / "demo" / "mask_soft.png")
    assert by_path["light"] == by_name["light"]


def _demo_mask_array() -> np.ndarray:
    """The demo's exact mask as an estimator would hand it over: an 8-bit gray array."""
    from PIL import Image

    return np.asarray(Image.open(ROOT / "assets" / "demo" / "mask.png").convert("L"))


def test_a_numpy_mask_of_any_dtype_gives_the_files_answer():
    file_result = umbra.estimate(DEMO)
    gray = _demo_mask_array()
    for array in [gray, gray > 127, gray.astype(np.float32) / 255.0, gray.astype(np.uint16) * 257]:
        r = umbra.estimate(DEMO, mask=array)
        assert r["mask"] == "<array>"
        assert r["light"] == file_result["light"], array.dtype
        assert r["iou"] == file_result["iou"]


def test_a_faulty_array_mask_is_warned_and_a_bad_one_refused():
    white = np.ones((480, 640), dtype=bool)
    codes = [w["code"] for w in umbra.estimate(DEMO, mask=white)["warnings"]]
    assert "mask_inverted" in codes
    with pytest.raises(umbra.InputError) as e:
        umbra.estimate(DEMO, mask=np.zeros((10, 10, 3), dtype=np.uint8))
    assert e.value.field == "mask"
    with pytest.raises(umbra.InputError):
        umbra.estimate(DEMO, mask=np.full((480, 640), 2.0))
    with pytest.raises(umbra.InputError) as e:
        umbra.estimate(DEMO, mask=np.zeros((100, 100), dtype=np.uint8))
    assert "640 × 480" in str(e.value) or "camera.image_size" in str(e.value)


def test_input_errors_name_the_file_and_field_and_are_value_errors(tmp_path):
    with pytest.raises(ValueError) as e:
        umbra.estimate(tmp_path / "missing.toml")
    assert isinstance(e.value, umbra.InputError)
    assert "missing.toml" in e.value.file
    bad = tmp_path / "scene.toml"
    bad.write_text(DEMO.read_text().replace("size = 1.0\n", "size = -1.0\n", 1))
    with pytest.raises(umbra.InputError) as e:
        umbra.Scene.load(bad)
    assert e.value.field == "marker.size", (e.value.field, str(e.value))
    with pytest.raises(umbra.InputError) as e:
        umbra.estimate(DEMO, alpha_deg=10)
    assert e.value.field == "alpha_deg" and "thesis" in str(e.value)


def test_method_none_follows_the_scenes_search_section(tmp_path):
    for name in ["scene.toml", "mask.png", "mask_soft.png", "frame.png", "frame_with_object.png"]:
        shutil.copy(DEMO.parent / name, tmp_path / name)
    scene = tmp_path / "scene.toml"
    scene.write_text(DEMO.read_text() + '\n[search]\nmethod = "thesis"\nm = 9\nn = 17\nr = 1\n')
    r = umbra.estimate(scene)
    assert r["method"] == "thesis" and r["params"]["m"] == 9
    assert umbra.estimate(scene, method="umbra")["method"] == "umbra"


def test_scene_and_pose_as_the_command_line_resolves_them(tmp_path):
    s = umbra.Scene.load(DEMO)
    assert s.camera.K.shape == (3, 3) and s.camera.image_size == (640, 480)
    assert abs(np.linalg.det(s.camera.R) - 1.0) < 1e-9
    assert s.truth["kind"] == "gt" and set(s.masks) == {"gt", "soft"}
    assert s.pose["source"] == "file"
    detected = umbra.Scene.load(MARKER_POSE)
    assert detected.pose["source"] == "detected" and detected.pose["family"] == "tag36h11"
    p = umbra.pose(MARKER_POSE)
    pose_json = tmp_path / "pose.json"
    out = subprocess.run([str(umbra_bin()), "pose", str(MARKER_POSE), "--json", str(pose_json)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    cli = json.loads(pose_json.read_text())
    assert set(p) == set(cli)
    assert p["R"] == cli["R"] and p["t"] == cli["t"]
    assert np.allclose(np.array(p["R"]), detected.camera.R)


def test_the_gil_is_released_and_ctrl_c_cancels_a_search():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.005)

    # A process started in the background by a non-interactive shell (as a CI script may start
    # it) inherits SIGINT ignored, and then Python installs no handler and interrupt_main does
    # nothing: install Python's own handler for this test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    t = threading.Thread(target=count)
    t.start()
    timer = threading.Timer(0.6, _thread.interrupt_main)
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            umbra.estimate(DEMO, method="thesis", r=40, m=257, n=1025)
    finally:
        stop.set()
        t.join()
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    elapsed = time.monotonic() - started
    assert elapsed < 5.0, f"the search did not stop on Ctrl-C ({elapsed:.1f} s)"
    assert len(ticks) > 20, "another Python thread did not run during the search"


def test_the_visible_shadow_of_the_answer_matches_the_mask():
    r = umbra.estimate(DEMO)
    shadow = umbra.visible_shadow(DEMO, r["light"])
    mask = _demo_mask_array() > 127
    assert shadow.shape == mask.shape == (480, 640)
    tp = np.count_nonzero(shadow & mask)
    iou = tp / np.count_nonzero(shadow | mask)
    assert abs(iou - r["iou"]) < 1e-9, (iou, r["iou"])
    with pytest.raises(umbra.InputError):
        umbra.visible_shadow(DEMO, [0.0, 0.0, 0.0])
