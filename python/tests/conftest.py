"""Shared fixtures: the DOGHI stand-in on the isotropic rig, a pose set and
noise-free readings of a drawn truth (what the crate's own tests use)."""

import numpy as np
import pytest

import wirecal


@pytest.fixture(scope="session")
def model():
    return wirecal.Model("doghi", "isotropic")


@pytest.fixture(scope="session")
def poses(model):
    return model.uniform_poses(40, seed=3)


@pytest.fixture(scope="session")
def truth(model):
    return wirecal.draw_truth(model, seed=2)


@pytest.fixture(scope="session")
def readings(model, poses, truth):
    return model.readings(poses, truth)


@pytest.fixture()
def rng():
    return np.random.default_rng(7)
