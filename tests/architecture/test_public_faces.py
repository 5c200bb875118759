"""The public faces of the libraries: ``sim`` and ``rlpr`` export, through ``__all__``, the
names a user needs (docs/library.md), each the object of the module that defines it, and
importing them loads neither a package above them nor what they keep out (gymnasium, the web
app)."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import rlpr
import sim

ROOT = Path(__file__).resolve().parents[2]
FACES = {"sim": sim, "rlpr": rlpr}

REQUIRED = {
    "sim": {"load_world", "World", "SimConfig", "Simulator", "WorldError", "Pose", "FORWARD",
            "TURN_LEFT", "TURN_RIGHT", "GOAL", "COLLISION", "TIMEOUT"},
    "rlpr": {"LearnConfig", "TrainConfig", "new_state", "run_training", "vote_transfer",
             "weighted_transfer", "policy_confidence", "observation_confidence", "load_policy",
             "load_transferred", "save_transferred", "Policy", "TransferredPolicy",
             "RegionConfig", "Variant", "num_bits", "bit_labels", "evaluate", "EvalConfig",
             "LoadedPolicy", "initialise_from_transfer"},
}


@pytest.mark.parametrize("package", sorted(FACES))
def test_every_name_in_all_exists(package: str) -> None:
    face = FACES[package]
    assert face.__doc__, f"{package} has no docstring"
    names = face.__all__
    assert len(names) == len(set(names)), f"{package}.__all__ repeats a name"
    missing = [name for name in names if not hasattr(face, name)]
    assert not missing, f"{package}.__all__ names what {package} does not have: {missing}"
    assert not REQUIRED[package] - set(names), f"{package}.__all__ lacks " \
        f"{sorted(REQUIRED[package] - set(names))}"


@pytest.mark.parametrize("package", sorted(FACES))
def test_no_public_name_hides_a_module(package: str) -> None:
    """``rlpr.regions`` must stay the module: a function exported under a module's name
    would replace the package attribute, and ``import rlpr.regions as r`` would give it."""
    face = FACES[package]
    modules = {info.name for info in pkgutil.iter_modules(face.__path__)}
    assert not modules & set(face.__all__), f"{package}.__all__ hides modules"
    for name in modules:
        module = importlib.import_module(f"{package}.{name}")
        assert getattr(face, name) is module, f"{package}.{name} is not the module"


@pytest.mark.parametrize("package", sorted(FACES))
def test_each_name_is_its_defining_modules_object(package: str) -> None:
    face = FACES[package]
    for name in face.__all__:
        value = getattr(face, name)
        home = getattr(value, "__module__", None)
        if home is None or not home.startswith(f"{package}."):
            continue  # constants, type aliases
        assert getattr(importlib.import_module(home), name) is value, f"{package}.{name}"


def test_the_names_import_from_the_package() -> None:
    from rlpr import (
        EvalConfig,
        LearnConfig,
        TrainConfig,
        evaluate,
        load_policy,
        policy_confidence,
        run_training,
        vote_transfer,
        weighted_transfer,
    )
    from rlpr.evaluation import evaluate as evaluate_home
    from rlpr.transfer import vote_transfer as vote_home
    from sim import SimConfig, Simulator, World, load_world

    assert vote_transfer is vote_home and evaluate is evaluate_home
    assert TrainConfig().learn == LearnConfig() and EvalConfig().mode == "goal"
    assert TrainConfig().sim == SimConfig()
    assert callable(run_training) and callable(load_policy) and callable(weighted_transfer)
    assert policy_confidence([[1.0, 0.0, -1.0]]) == 0.0  # a zero Q': no conf
    world = load_world("office")
    assert isinstance(world, World) and Simulator(world).world is world


def _loaded_by(statement: str) -> set[str]:
    """The top-level packages a fresh interpreter has loaded after ``statement``."""
    code = (f"{statement}\nimport json, sys\n"
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True)
    return set(json.loads(done.stdout.splitlines()[-1]))


def test_importing_the_faces_stays_in_its_layer() -> None:
    """``import sim`` loads nothing of ours above it, ``import rlpr`` only sim; neither loads
    gymnasium (its env is imported by name, ``sim.env`` / ``rlpr.env``) or the web stack."""
    kept_out = {"gymnasium", "matplotlib", "fastapi", "viser", "uvicorn", "dask"}
    for statement, ours in (("import sim", {"sim"}), ("import rlpr", {"sim", "rlpr"})):
        loaded = _loaded_by(statement)
        assert loaded & {"sim", "rlpr", "repro", "app", "bench"} == ours, statement
        assert not loaded & kept_out, f"{statement} loads {sorted(loaded & kept_out)}"
