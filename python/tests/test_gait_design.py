"""Gait design from Python: shoal.geometry, shoal.gait and shoal.optimize give what the CLI
gives, and the notebook examples/python/gait_design.ipynb runs from top to bottom."""

import json
import os
import subprocess

import numpy as np
import pytest

import shoal

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SHOAL = os.environ.get("SHOAL_BIN", os.path.join(ROOT, "target", "debug", "shoal"))


def test_geometry_at_equals_the_cli():
    cli = json.loads(
        subprocess.run(
            [SHOAL, "geometry", "three_link", "--at", "a1=0.5,a2=-0.3", "--params", "l1=0.8"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    py = shoal.geometry("three_link", at={"a1": 0.5, "a2": -0.3}, params={"l1": 0.8})
    assert isinstance(py["connection"], np.ndarray) and py["connection"].shape == (3, 2)
    assert np.array_equal(py["connection"], np.asarray(cli["connection"]))
    assert np.array_equal(py["curvature"], np.asarray(cli["curvature"]))
    mixed = shoal.geometry("two_link", at={"alpha": 0.4})
    assert mixed["gamma"].shape == (3,) and set(mixed["momentum_coefficients"]) == {
        "alphadot*alphadot", "alphadot*p", "p*p"}


def test_geometry_grid_is_shaped_like_the_grid_and_nan_on_the_singular_set():
    f = shoal.geometry("three_link", grid={"a1": (-1.0, 1.0, 21), "a2": (-1.0, 1.0, 11)})
    assert f["F_x"].shape == (21, 11)
    s = f["singular"].astype(bool)
    assert s.any() and np.isnan(f["A_x_a1"][s]).all() and np.isfinite(f["A_x_a1"][~s]).all()
    with pytest.raises(shoal.GeometryError):
        shoal.geometry("three_link", grid={"a1": (-1.0, 1.0, 21)})


def test_gait_equals_the_cli(tmp_path):
    path = os.path.join(ROOT, "scenarios", "gaits", "three_link_circle.toml")
    subprocess.run([SHOAL, "gait", path, "--out", str(tmp_path), "--no-figures"], check=True, capture_output=True)
    cli = json.loads((tmp_path / "gait.json").read_text())
    py = shoal.gait(path)
    for k in ["net_displacement", "bvi", "stokes"]:
        assert np.array_equal(py[k], np.asarray(cli[k])), k
    assert py["efficiency"] == cli["efficiency"]


def test_the_gait_design_notebook_runs():
    import nbclient  # run-tests installs them (PyPI)
    import nbformat

    nb = nbformat.read(os.path.join(ROOT, "examples", "python", "gait_design.ipynb"), as_version=4)
    os.environ["SHOAL_ROOT"] = ROOT
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": ROOT}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    # the last cells printed the optimum and its check by simulation
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "converged" in text and "net (run)" in text
