"""`colearn snapshot`: the handover rendered off-screen at each phase into one PNG."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

pytest.importorskip("pybullet")
from colearn_cli.cli.main import app  # noqa: E402

pytestmark = pytest.mark.physics


def test_snapshot_writes_one_png_grid_of_the_handover(tmp_path):
    out = tmp_path / "pics" / "scene.png"
    res = CliRunner().invoke(app, ["snapshot", "--world", "pybullet", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.shape[0] > 600 and img.shape[1] > 1600  # 2 rows x 4 frames of 480 x 360
    assert img[..., :3].std() > 0.05  # a picture, not a blank canvas


@pytest.mark.parametrize(
    "args, says",
    [
        (
            ["--world", "events", "--out", "x.png"],
            "--world events: no picture of this world; allowed: pybullet",
        ),
        (["--out", "x.jpg"], "--out x.jpg: not a .png file name"),
    ],
)
def test_snapshot_refuses_bad_input_in_one_line(tmp_path, args, says):
    res = CliRunner().invoke(app, ["snapshot", *args])
    assert res.exit_code == 2
    assert says in res.output


def test_pybullet_prints_no_build_banner_and_stdout_still_works():
    # the C module prints "pybullet build time: ..." at import (C stdio, not Python's streams),
    # so the probe is a separate process writing into pipes, as `colearn snapshot | ...` does
    import subprocess
    import sys

    code = (
        "print('before', flush=True)\n"
        "from colearn_cli.worlds.pybullet_import import import_pybullet\n"
        "pb = import_pybullet()\n"
        "print('after', pb.isNumpyEnabled() in (0, 1))\n"
        "import sys; print('errors still shown', file=sys.stderr)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout == "before\nafter True\n"
    assert res.stderr == "errors still shown\n"
