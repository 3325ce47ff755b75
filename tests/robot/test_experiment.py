"""configs/scan.yaml composed with Hydra's compose API and run end to end (short scans)."""

import json
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate
from omegaconf import open_dict

from usflow.robot.experiment import run_experiment
from usflow.robot.summary import write_summary

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["duration_s=3.5", "hold_s=0.5", "robot.rate_hz=250", "imaging.rate_hz=4",
         "imaging.scene._args_.1.image_size=64"]


def _compose(overrides, out_dir=None):
    with initialize_config_dir(config_dir=str(ROOT / "configs"), version_base="1.3"):
        cfg = compose(config_name="scan", overrides=overrides)
    with open_dict(cfg):
        cfg.output_dir = str(out_dir)
        cfg.root_dir = str(ROOT)
    return cfg


@pytest.mark.parametrize("trajectory", ["manual", "bayesopt", "pointcloud"])
@pytest.mark.parametrize("surface", ["flat", "cylinder", "saddle"])
def test_every_surface_and_trajectory_config_plans_on_the_body(surface, trajectory):
    quick = ["trajectory.max_palpations=12", "trajectory.min_palpations=10"] if trajectory == "bayesopt" else []
    cfg = _compose([f"surface={surface}", f"trajectory={trajectory}", *quick])
    body = instantiate(cfg.surface)
    plan = instantiate(cfg.trajectory)(body, 0)
    assert body.name == surface and len(plan.trajectory) >= 2
    assert np.all(np.abs(body.penetration(plan.trajectory.positions)[0]) < 0.005)


@pytest.mark.parametrize("controller", ["slerp", "ff", "slerp_ff_fixed", "slerp_ff_var"])
def test_every_controller_config_instantiates(controller):
    ctrl = instantiate(_compose([f"controller={controller}"]).controller)
    assert ctrl.orientation == {"slerp": "slerp", "ff": "ff"}.get(controller, "hybrid")
    np.testing.assert_allclose(ctrl.force.desired, [0, -8, 0])


def test_scan_experiment_writes_tables_traces_and_figures(tmp_path):
    pytest.importorskip("usflow.sim", reason="the phantom simulator (usflow.sim) is not available")
    out = tmp_path / "run"
    metrics = run_experiment(_compose(["controller=slerp_ff_fixed", "surface=saddle", "trajectory=manual", *SHORT], out))
    runs = metrics["runs"]
    assert set(runs) == {"controller", "locked", "force_off"}
    assert all(r["stop_reason"] is None for r in runs.values())
    assert runs["locked"]["zncc_mean"] > 0.98  # static, normal, exactly 8 N: only the scanner noise
    assert runs["locked"]["zncc_mean"] > runs["controller"]["zncc_mean"] > runs["force_off"]["zncc_mean"]
    assert runs["controller"]["force_mean_n"][1] == pytest.approx(-8.0, abs=0.8)  # a fast 3 s sweep
    for name in ("metrics.json", "results.md", "traces_controller.npz", "force_boxplots.png", "traces.png", "path.png",
                 "frames.png", "zncc.png"):
        assert (out / name).is_file(), name
    assert "SLERP+FF (K=0.5)" in (out / "results.md").read_text()
    assert json.loads((out / "metrics.json").read_text())["surface"] == "saddle"


def test_multirun_summary_gathers_jobs(tmp_path):
    pytest.importorskip("usflow.sim", reason="the phantom simulator (usflow.sim) is not available")
    for job, controller in enumerate(["slerp", "ff"]):
        extra = [] if job == 0 else ["bounds=null"]
        run_experiment(_compose([f"controller={controller}", "surface=flat", *SHORT, *extra], tmp_path / str(job)))
    text = write_summary(tmp_path)
    assert "## flat, manual trajectory" in text and "| SLERP |" in text and "| FF |" in text
    assert "| run | flat (manual) |" in text
    assert "locked (upper bound)" in text and "force off (lower bound)" in text
    assert (tmp_path / "summary.md").is_file() and (tmp_path / "force_boxplots_flat_manual.png").is_file()
    with pytest.raises(ValueError, match="holds no"):
        write_summary(tmp_path / "empty")


def test_scan_writes_into_the_repository_from_any_working_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("USFLOW_ROOT", str(ROOT))
    monkeypatch.chdir(tmp_path)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "configs"), version_base="1.3"):
        cfg = compose(config_name="scan", return_hydra_config=True)
    assert Path(cfg.hydra.run.dir).parent == ROOT / "outputs" / "scan" / "runs"
    assert Path(cfg.hydra.sweep.dir).parent == ROOT / "outputs" / "scan" / "multiruns"
