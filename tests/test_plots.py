"""plot: every figure of Fellag & Belhocine (Figs. 4-8) is written, non-empty, in png and pdf; run
--plot makes them at the end of a run; bad arguments give one line."""

from __future__ import annotations

import pytest
from PIL import Image

from conftest import SCENARIOS
from twin.apps.cli import main
from twin.analysis.plots import FIGURES, make_figures
from twin.io.replay import load_replay


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("plots") / "run"
    assert main(["run", str(SCENARIOS / "sta3_tracking.yaml"), "--out", str(out), "--set", "duration=13",
                 "--set", "metrics.settle_window=2", "--plot"]) == 0
    return out


def test_run_plot_writes_every_figure_as_a_real_image(run_dir):
    for name in FIGURES:
        path = run_dir / "plots" / f"{name}.png"
        with Image.open(path) as img:
            assert img.width > 500 and img.height > 300
            assert len(img.convert("L").getcolors(1 << 16)) > 20  # drawn curves, not a blank page


def test_figures_have_labelled_axes_in_degrees_and_the_zoom_inset(run_dir):
    figs = make_figures(load_replay(run_dir))
    assert set(figs) == set(FIGURES)
    pitch = figs["fig4_pitch"].axes
    assert [a.get_ylabel() for a in pitch] == ["pitch (deg)", "pitch rate (deg/s)", "x5 = P + f (deg/s²)"]
    assert all(len(a.lines) >= 1 for a in pitch)
    volts = figs["fig6_voltages"].axes
    assert len(volts) == 2 and all(len(a.child_axes) == 1 for a in volts)  # each with its zoom inset
    lo, hi = volts[0].child_axes[0].get_xlim()
    assert 10.9 <= lo and hi <= 12.1  # the paper's 11-12 s
    import matplotlib.pyplot as plt
    for f in figs.values():
        plt.close(f)


def test_plot_pdf_and_bad_arguments(run_dir, tmp_path, capsys):
    assert main(["plot", str(run_dir), "--out", str(tmp_path / "pdf"), "--format", "pdf"]) == 0
    for name in FIGURES:
        data = (tmp_path / "pdf" / f"{name}.pdf").read_bytes()
        assert data.startswith(b"%PDF") and len(data) > 5000
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert main(["plot", str(run_dir), "--out", "/proc/no/such"]) == 2
    with pytest.raises(SystemExit) as exc:  # argparse's choices check, one line too
        main(["plot", str(run_dir), "--format", "svg"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(e.startswith("aero2-twin: error: ") for e in err)
