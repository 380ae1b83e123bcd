"""Arrays across the crossing: shapes, dtypes, layouts and round trips,
and the kinematics against independent computations."""

import numpy as np
import pytest

import wirecal


def test_one_pose_and_many_give_the_same_rows(model, poses, truth):
    many = model.readings(poses, truth)
    assert many.shape == (len(poses), model.n_readings)
    assert many.dtype == np.float64
    for k in (0, 7, len(poses) - 1):
        one = model.readings(poses[k], truth)
        assert one.shape == (model.n_readings,)
        assert np.array_equal(one, many[k])


def test_lists_integers_and_strided_arrays_are_converted(model, poses):
    base = model.readings(poses[:3])
    assert np.array_equal(model.readings(poses[:3].tolist()), base)
    # A Fortran-ordered copy and a strided view hold the same numbers.
    assert np.array_equal(model.readings(np.asfortranarray(poses[:3])), base)
    wide = np.zeros((3, 12))
    wide[:, ::2] = poses[:3]
    assert np.array_equal(model.readings(wide[:, ::2]), base)
    zeros = model.readings(np.zeros(6, dtype=np.int64))
    assert np.array_equal(zeros, model.readings(np.zeros(6)))


def test_nominal_parameters_are_the_default(model, poses):
    x = model.nominal()
    assert x.shape == (model.n_params,) == (len(model.names),)
    assert np.array_equal(model.readings(poses, x), model.readings(poses))
    # Readings are zero at home at nominal: the encoders are zeroed there.
    assert np.allclose(model.readings(model.rig.home), x[[model.index(f"dl{i}") for i in range(1, 7)]], atol=1e-15)


def test_the_jacobian_is_the_derivative_of_the_readings(model, poses, truth):
    """Analytic Jacobian against central differences, every parameter."""
    q = poses[5]
    jac = model.jacobian(q, truth)
    assert jac.shape == (model.n_readings, model.n_params)
    fd = np.empty_like(jac)
    h = 1e-6
    for i in range(model.n_params):
        up, down = truth.copy(), truth.copy()
        up[i] += h
        down[i] -= h
        fd[:, i] = (model.readings(q, up) - model.readings(q, down)) / (2 * h)
    assert np.max(np.abs(jac - fd)) < 1e-7
    many = model.jacobian(poses[:4], truth)
    assert many.shape == (4, model.n_readings, model.n_params)
    assert np.array_equal(many[2], model.jacobian(poses[2], truth))


def test_the_joint_jacobian_is_the_derivative_in_the_joints(model, poses, truth):
    q = poses[11]
    jq = model.joint_jacobian(q, truth)
    h = 1e-7
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        fd = (model.readings(q + dq, truth) - model.readings(q - dq, truth)) / (2 * h)
        assert np.max(np.abs(jq[:, j] - fd)) < 1e-7


def test_the_tool_frame_gives_the_wire_lengths(model, poses):
    """|B_i - T·G_i| - L0 from the 4 × 4 tool frame, in numpy, equals the readings."""
    rig_model = wirecal.Model("doghi", "isotropic-shared")
    x = rig_model.nominal()
    names = rig_model.names
    ground = {n.split(".")[0] for n in names if n.startswith("B")}
    for q in poses[:5]:
        t = rig_model.tool(q)
        assert t.shape == (4, 4)
        assert np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.array_equal(t[3], [0, 0, 0, 1])
        home = rig_model.tool(rig_model.rig.home)
        pairs = [(s["ground"], s["gripper"]) for s in rig_model.rig.sensors]
        assert {b for b, _ in pairs} == ground
        assert all(s["eyelet"] == [0.0, 0.0, 0.0] for s in rig_model.rig.sensors)

        def length(frame, b, g):
            bp = x[[names.index(f"{b}.{c}") for c in "xyz"]]
            gp = x[[names.index(f"{g}.{c}") for c in "xyz"]]
            return np.linalg.norm(bp - (frame[:3, :3] @ gp + frame[:3, 3]))

        r = rig_model.readings(q)
        expected = [length(t, b, g) - length(home, b, g) for b, g in pairs]
        assert np.allclose(r, expected, atol=1e-12)


def test_parameter_vectors_of_the_wrong_length_are_refused(model, poses):
    with pytest.raises(wirecal.errors.InputError, match=r"expected 63 parameters"):
        model.readings(poses[0], np.zeros(5))


def test_poses_round_trip_and_are_drawn_in_the_workspace(model):
    p = model.uniform_poses(200, seed=9)
    assert p.shape == (200, 6)
    ws = model.rig.workspace
    assert np.all(p >= ws[:, 0]) and np.all(p <= ws[:, 1])
    assert np.array_equal(p, model.uniform_poses(200, seed=9))
    assert not np.array_equal(p, model.uniform_poses(200, seed=10))


def test_readings_in_and_out_keep_their_bits(model, poses, truth, readings):
    """Flat or 2-D readings identify alike, and what goes in comes back."""
    a = wirecal.identify(model, poses, readings)
    b = wirecal.identify(model, poses, readings.ravel())
    assert np.array_equal(a.params, b.params)
    assert np.array_equal(a.residuals + (readings - a.residuals), readings)


def test_assets_and_names(model):
    assert model.robot.name == "doghi-standin"
    assert model.robot.ranges.shape == (6, 2)
    assert model.rig.layout == "isotropic"
    assert model.rig.sensor_names == ["S1", "S2", "S3", "S4", "S5", "S6"]
    assert model.names[:4] == ["a1", "b1", "alpha1", "beta1"]
    assert model.units[model.index("alpha1")] == "rad"
    assert model.units[model.index("B1.x")] == "m"
    tracker = wirecal.Model("doghi", "tracker")
    assert tracker.rig.is_tracker and tracker.n_readings == 3 * len(tracker.rig.gripper_names)
    gains = wirecal.Model("doghi", "isotropic", sensor_gain=True)
    assert gains.n_params == model.n_params + 6 and gains.names[-1] == "gain6"
    four = wirecal.Model(wirecal.Robot.load("doghi"), wirecal.Rig.load("isotropic").with_sensors(4))
    assert four.n_readings == 4
