"""Identifiability, identification and prediction from Python, against
what the model itself says (noise-free readings of a drawn truth)."""

import pathlib

import numpy as np
import pytest

import wirecal


def test_noise_free_readings_give_back_the_truth_in_the_identifiable_subset(model, poses, truth):
    # The held parameters (the gauge) at nominal in the truth too: the rest
    # is identifiable, so the fit must return the truth itself.
    held = wirecal.identifiability(model, poses).fixed_indices
    x_true = truth.copy()
    x_true[held] = model.nominal()[held]
    readings = model.readings(poses, x_true)
    fit = wirecal.identify(model, poses, readings)
    assert fit.summary.converged, fit.summary.report()
    assert fit.summary.algorithm == "newton_raphson"
    s = fit.subset_indices
    assert fit.subset == [model.names[i] for i in s]
    assert sorted(s + held) == list(range(model.n_params))
    assert np.max(np.abs(fit.residuals)) < 1e-12
    assert np.max(np.abs(fit.params - x_true)) < 1e-9
    assert np.array_equal(fit.params[held], model.nominal()[held])
    assert fit.analysis.fixed_indices == held
    assert fit.sigma.shape == (len(s),) and fit.covariance.shape == (len(s), len(s))
    assert np.allclose(np.diag(fit.covariance), fit.sigma**2)
    assert np.allclose(np.diag(fit.correlation), 1.0)


def test_residuals_are_the_readings_less_the_model(model, poses, truth, readings, rng):
    noisy = readings + rng.normal(0, 1e-4, readings.shape)
    fit = wirecal.identify(model, poses, noisy)
    assert np.array_equal(fit.residuals, noisy - model.readings(poses, fit.params))
    assert np.array_equal(fit.residuals_before, noisy - model.readings(poses))
    rms = np.sqrt(np.mean(fit.residuals**2))
    assert rms == pytest.approx(fit.summary.final_rms, rel=1e-12)
    assert np.sqrt(np.mean(fit.residuals_before**2)) == pytest.approx(fit.summary.initial_rms, rel=1e-12)
    # σ̂ from the residuals: √(Σe² / (m − p)).
    m, p = noisy.size, len(fit.subset)
    assert fit.noise_sigma == pytest.approx(np.sqrt(np.sum(fit.residuals**2) / (m - p)), rel=1e-12)
    assert np.array_equal(fit.predict(poses), model.readings(poses, fit.params))
    # The estimated parameters by name: their estimates and σ, as floats.
    rows = {r["name"]: r for r in fit.parameters}
    for k, (name, i) in enumerate(zip(fit.subset, fit.subset_indices)):
        assert (rows[name]["estimate"], rows[name]["sigma"]) == (fit.params[i], fit.sigma[k])
        assert rows[name]["nominal"] == model.nominal()[i]


def test_the_ekfs_identify_too(model, poses, truth, readings, rng):
    noisy = readings + rng.normal(0, 1e-4, readings.shape)
    nr = wirecal.identify(model, poses, noisy, noise_sigma=1e-4)
    for name, algorithm in [("ekf", "iterated_ekf"), ("ekf1", "one_pass_ekf")]:
        fit = wirecal.identify(model, poses, noisy, estimator=name, noise_sigma=1e-4)
        assert fit.summary.algorithm == algorithm
        assert fit.subset == nr.subset
        assert fit.summary.final_rms < 0.2 * fit.summary.initial_rms
    # A prior tighter than the readings can determine a parameter holds it
    # at nominal (held_weak): here every parameter but one.
    loose = wirecal.identify(model, poses, noisy, estimator="ekf", noise_sigma=1e-4)
    kept = loose.subset_indices[0]
    prior = np.full(model.n_params, 1e-6)
    prior[kept] = 1.0
    tight = wirecal.identify(model, poses, noisy, estimator="ekf", noise_sigma=1e-4, prior_sigma=prior)
    assert tight.subset == [model.names[kept]]
    status = {r["name"]: r["status"] for r in tight.parameters}
    assert status[model.names[kept]] == "identified"
    assert {status[n] for n in loose.subset[1:]} == {"held_weak"}
    x0 = model.nominal()
    held = np.arange(model.n_params) != kept
    assert np.array_equal(tight.params[held], x0[held]) and tight.params[kept] != x0[kept]
    # Every parameter held: nothing left to estimate.
    with pytest.raises(wirecal.errors.UnidentifiableError, match="at least one parameter"):
        wirecal.identify(model, poses, noisy, estimator="ekf", noise_sigma=1e-4, prior_sigma=np.full(model.n_params, 1e-6))


def test_identifiability_names_the_gauge(model, poses):
    a = wirecal.identifiability(model, poses)
    # The isotropic rig's 63 parameters less the 9 gauge directions (6 world, 3 gripper).
    assert (a.rank, len(a.names), len(a.null_space)) == (54, 63, 9)
    gauges = sorted(c["gauge"] for c in a.null_space)
    assert gauges == ["gripper_frame"] * 3 + ["world_frame"] * 6
    assert set(a.fixed) == {c["terms"][0][0] for c in a.null_space}
    assert a.selected_indices + a.fixed_indices != [] and sorted(a.selected_indices + a.fixed_indices) == list(range(63))
    sv = a.singular_values
    assert np.all(np.diff(sv) <= 0) and sv[a.rank] < a.rtol * sv[0] < sv[a.rank - 1]
    assert a.to_dict()["rank"] == 54
    # A priority moves which parameters are held, not how many.
    b = wirecal.identifiability(model, poses, priority="tool,robot,gripper,dl,ground")
    assert b.rank == 54 and set(b.selected) >= {"a7", "b7", "c7"}


def test_identification_of_a_tracker_s_points(poses):
    tracker = wirecal.Model("doghi", "tracker")
    truth = wirecal.draw_truth(tracker, seed=4)
    points = tracker.readings(poses, truth)
    assert points.shape == (len(poses), tracker.n_readings)
    fit = wirecal.identify(tracker, poses, points)
    assert fit.summary.converged and np.max(np.abs(fit.residuals)) < 1e-11


def test_predicted_accuracy(model):
    cal, ctl = model.uniform_poses(60, seed=1), model.uniform_poses(20, seed=2)
    p = wirecal.predict(model, cal, ctl)
    assert p.calibration["poses"] == 60 and p.control["poses"] == 20
    # The structural subset (rank 54) less the parameters the reading noise
    # would determine worse than their prior.
    structural = wirecal.identifiability(model, cal)
    assert set(p.subset) < set(structural.selected)
    assert set(p.held) <= set(structural.selected) - set(p.subset)
    s = len(p.subset) + len(p.held)
    assert p.covariance.shape == (s, s)
    at = p.at(ctl[0])
    assert set(at) == {"position", "rotation", "floor_position", "floor_rotation"}
    # Half the reading noise and no joint scatter: a smaller position error
    # (no longer half: the noise chooses which parameters are held as weak,
    # and a held parameter's error is its prior's, whatever the noise).
    quiet = wirecal.predict(model, cal, ctl, joint_sigma=0.0, lost_motion=0.0, reading_sigma=5e-5, resolution=0.0)
    quieter = wirecal.predict(model, cal, ctl, joint_sigma=0.0, lost_motion=0.0, reading_sigma=2.5e-5, resolution=0.0)
    assert quieter.over(ctl)["position"] < quiet.over(ctl)["position"]
    assert p.over(ctl)["position"] == pytest.approx(p.control["e_spos"], rel=1e-12)


def test_a_seven_joint_arm_takes_poses_and_budget_figures_of_its_joint_count():
    # The FR3 on the rig synthesised for it: joint vectors are (n, 7), a
    # budget figure one value or seven, and either of another width is
    # refused naming both counts.
    root = pathlib.Path(__file__).resolve().parents[2]
    fr3 = wirecal.Model(root / "assets/robots/fr3.toml", root / "assets/rigs/fr3-isotropic.toml")
    cal, ctl = fr3.uniform_poses(60, seed=1), fr3.uniform_poses(20, seed=2)
    assert cal.shape == (60, 7) and fr3.rig.home.shape == (7,) and fr3.robot.ranges.shape == (7, 2)
    p = wirecal.predict(fr3, cal, ctl)
    assert p.calibration["poses"] == 60 and p.control["poses"] == 20
    assert p.over(ctl)["position"] == pytest.approx(p.control["e_spos"], rel=1e-12)
    assert set(p.at(ctl[0])) == {"position", "rotation", "floor_position", "floor_rotation"}
    # One figure per joint equals the same figure given once.
    once = wirecal.predict(fr3, cal, ctl, joint_sigma=1e-4, lost_motion=0.0)
    each = wirecal.predict(fr3, cal, ctl, joint_sigma=[1e-4] * 7, lost_motion=np.zeros(7))
    assert once.control["e_spos"] == each.control["e_spos"]
    with pytest.raises(wirecal.errors.InputError, match=r"^calibration: expected joint angles of shape \(7,\) or \(n, 7\) \(one per joint of robot `fr3`\), rad, found shape \[60, 6\]"):
        wirecal.predict(fr3, cal[:, :6])
    with pytest.raises(wirecal.errors.InputError, match=r"^joint_sigma: expected one figure or 7 \(one per joint of robot `fr3`\)"):
        wirecal.predict(fr3, cal, ctl, joint_sigma=[1e-4] * 6)
    with pytest.raises(wirecal.errors.InputError, match=r"^q: expected joint angles of shape \(7,\)"):
        fr3.readings(np.zeros(6))
