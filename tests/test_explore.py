"""drake-hand explore: the sliders, driven through Meshcat's Python API, re-solve and re-publish."""

import base64
import re
import shutil
import subprocess

import msgpack
import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.explore import OBJECT_PATH, SLIDERS, TARGET_SETS, Explorer
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.viz.recording import FORCES_PATH, start_meshcat


def _link_path(meshcat, link: int) -> str:
    """The visualizer's path of a link, read from what the server holds (StaticHtml's commands)."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", meshcat.StaticHtml())
    paths = {msgpack.unpackb(base64.b64decode(blob), raw=False).get("path", "") for blob in blobs}
    return next(p for p in paths if p.endswith(f"/link_{link}"))


def _matrix(meshcat, path: str) -> np.ndarray:
    return np.array(msgpack.unpackb(meshcat._GetPackedTransform(path), raw=False)["matrix"]).reshape(4, 4).T


def _visible(meshcat, path: str) -> bool:
    return msgpack.unpackb(meshcat._GetPackedProperty(path, "visible"), raw=False)["value"]


@pytest.fixture(scope="module")
def explorer():
    lines = []
    dut = Explorer(meshcat=start_meshcat(), log=lines.append)
    dut.lines = lines
    return dut


def test_sliders_resolve_and_republish(explorer, finger):
    meshcat = explorer.meshcat
    assert set(meshcat.GetSliderNames()) >= {slider.name for slider in SLIDERS.values()}
    assert explorer.update() and not explorer.update()  # solved once; unchanged sliders: nothing to do
    tip = _link_path(meshcat, finger.num_links)
    before = _matrix(meshcat, tip)

    meshcat.SetSliderValue(SLIDERS["tendon_N"].name, 2.0)
    assert explorer.update()
    after = _matrix(meshcat, tip)
    assert not np.allclose(before[:3, 3], after[:3, 3], atol=1e-6)  # the fingertip moved

    # What it shows is the closing of the same placement solved here (0.1 mN: the solver's own tolerance).
    lift = float(np.max(finger.contact_surface_offset_m))
    cylinder = Cylinder(0.06, (0.03, lift + 0.0005 + 0.03))
    reference = QuasistaticSolver([cylinder], QuasistaticParameters(mu=0.0), model=finger.model).close(2.0)
    np.testing.assert_allclose(explorer.shown.q_rad, reference.q_rad, atol=1e-6)
    shown = sum(_visible(meshcat, f"{FORCES_PATH}/{slot}") for slot in range(7))
    assert shown == sum(1 for c in reference.contacts if c.normal_force_N != 0)

    # The object follows the diameter and height sliders: centre y = d + h + D/2.
    meshcat.SetSliderValue(SLIDERS["diameter_mm"].name, 40.0)
    meshcat.SetSliderValue(SLIDERS["height_mm"].name, 2.0)
    assert explorer.update()
    np.testing.assert_allclose(_matrix(meshcat, OBJECT_PATH)[:2, 3], [0.03, lift + 0.002 + 0.02], atol=1e-12)
    assert "D = 40 mm" in explorer.lines[-1]


def test_a_failed_closing_is_shown_not_raised(explorer, monkeypatch):
    """A closing that fails (here made to) leaves the finger open, hides the arrows, logs the reason."""
    from drake_hand.errors import SolverError

    class Failing:
        def close(self, tendon_N):
            raise SolverError("the closing never comes to rest")

    meshcat = explorer.meshcat
    monkeypatch.setattr(explorer, "_solver", lambda cylinder, mu: Failing())
    meshcat.SetSliderValue(SLIDERS["tendon_N"].name, 6.0)
    assert explorer.update()
    assert explorer.shown.error and "never comes to rest" in explorer.lines[-1]
    assert not any(_visible(meshcat, f"{FORCES_PATH}/{slot}") for slot in range(7))
    assert np.all(explorer.shown.q_rad == 0)


def test_explore_command_serves_and_stops(capsys):
    assert main(["explore", "--duration", "0.5", "--json"]) == 0
    out, err = capsys.readouterr()
    assert '"solves": 1' in out and "http://localhost:" in err
    assert main(["explore", "--duration", "-1"]) == 2


CHROMIUM = next((name for name in ("chromium", "chromium-browser", "google-chrome") if shutil.which(name)), None)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="needs a headless Chromium (apt-get install chromium)")
def test_the_live_page_renders_the_scene(explorer, tmp_path):
    """A headless Chromium screenshot of the live page shows the object's colour (the scene drew)."""
    explorer.meshcat.SetSliderValue(SLIDERS["tendon_N"].name, 5.0)
    explorer.update()
    shot = tmp_path / "explore.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                    "--disable-background-networking", "--window-size=800,600", "--virtual-time-budget=5000",
                    f"--screenshot={shot}", explorer.meshcat.web_url()], capture_output=True, timeout=120, check=True)
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    # The object is drawn in OBJECT_COLOR (0.9, 0.75, 0.3) at alpha 0.6 over the grey background:
    # some pixels are clearly yellow (red and green well above blue).
    yellow = (pixels[..., 0] - pixels[..., 2] > 0.25) & (pixels[..., 1] - pixels[..., 2] > 0.15)
    assert yellow.mean() > 0.01


def test_the_target_set_slider_says_whether_the_closing_presses_it(explorer):
    """The default placement (D 60 mm at x 30 mm, h 0.5 mm, T 5 N) presses {3, 5, 7}, the sixth target."""
    meshcat = explorer.meshcat
    for name, value in (("tendon_N", 5.0), ("mu", 0.0), ("diameter_mm", 60.0), ("x_mm", 30.0), ("height_mm", 0.5)):
        meshcat.SetSliderValue(SLIDERS[name].name, value)
    meshcat.SetSliderValue(SLIDERS["target"].name, TARGET_SETS.index((3, 5, 7)) + 1)
    explorer.update()
    assert explorer.shown.pressed == (3, 5, 7) and explorer.shown.target_reached
    assert explorer.lines[-1].endswith("target {3,5,7} reached")
    meshcat.SetSliderValue(SLIDERS["target"].name, TARGET_SETS.index((2, 6, 7)) + 1)
    explorer.update()
    assert explorer.shown.target_reached is False and explorer.lines[-1].endswith("not reached")
