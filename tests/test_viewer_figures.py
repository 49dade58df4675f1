"""Figures of a spatial (6-D) record: the x-z and y-z projections of the path, and the orientation error."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def spatial_record(tmp_path_factory):
    from cooppin.record.record import load_record
    from cooppin.runner import RunOptions, simulate

    out = tmp_path_factory.mktemp("figs") / "ur5"
    simulate(RunOptions(scenario="two_ur5", duration=0.3), out=out, progress=False)
    return load_record(out)


def test_spatial_records_get_projections_and_the_orientation_error(spatial_record, tmp_path):
    import matplotlib.image as mpimg

    from cooppin.viz.figures import record_figures

    paths = record_figures({"npid": spatial_record}, tmp_path)
    names = [p.name for p in paths]
    assert names[:4] == ["xy_path.png", "tracking_errors.png", "path_projections.png", "orientation_error.png"]
    for path in paths[2:4]:
        assert np.std(mpimg.imread(path)) > 0.01, path.name


def test_the_projections_show_the_z_error(spatial_record):
    """The x-z panel plots z, where two_ur5's largest error lies."""
    from cooppin.viz.figures import orientation_error_figure, path_projections_figure

    fig = path_projections_figure({"npid": spatial_record}, "t")
    xz = fig.axes[1]
    assert xz.get_xlabel() == "x [m]" and xz.get_ylabel() == "z [m]"
    z = xz.lines[0].get_ydata()
    np.testing.assert_allclose(z, spatial_record.task("xo")[:, 2])
    fig = orientation_error_figure({"npid": spatial_record}, "t")
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), spatial_record.task("e")[:, 3])


def test_planar_records_keep_their_figures(tmp_path):
    from cooppin.errors import InputError
    from cooppin.record.record import load_record
    from cooppin.runner import RunOptions, simulate
    from cooppin.viz.figures import path_projections_figure

    simulate(RunOptions(duration=0.1), out=tmp_path / "r", progress=False)
    with pytest.raises(InputError, match="6-D"):
        path_projections_figure({"r": load_record(tmp_path / "r")}, "t")
