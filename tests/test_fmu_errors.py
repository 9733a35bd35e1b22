"""Bad input: each failure mode gives its status and a message naming what is wrong.

The statuses asserted are the ones the FMUs really return. The issue asks for fmi2Error
on an invalid parameter, a step that is not a multiple of ``dt`` and a non-finite input;
pythonfmu 0.7.0's native wrapper cannot return fmi2Error from Python (every Python
exception becomes fmi2Fatal, see docs/fmus.md "Return statuses"), so these calls return
fmi2Fatal after logging the explanation with status error. Off-plate gives fmi2Discard.
"""
from __future__ import annotations

import math

import pytest

from fmuhost import DISCARD, FATAL, FMICallException, Host

W = (1, 2, 3, 4)


def _errors(host):
    return host.messages("ERROR")


def _start(fmu_paths, name, params=None):
    host = Host(fmu_paths[name], name.lower())
    host.setup(0.0)
    host.fmu.enterInitializationMode()
    if params:
        host.set(params)
    return host


@pytest.mark.parametrize("name, params, expected", [
    ("Vehicle", {"m_b": -1.0, "beta4": 1.5, "k_t[2]": math.inf},
     ["m_b = -1.0: must be positive", "k_t[2] = inf: must be finite",
      "beta4 = 1.5: must lie in [0.0, 1.0)"]),
    ("Pavement", {"NM": 0, "modal_coupling": "both", "mu1": 0.5, "C": -3.0},
     ["NM = 0: must lie in [1, 1000]", "modal_coupling = 'both': must be one of",
      "mu1 = 0.5: must lie in [0.0, 0.5)", "C = -3.0: must be non-negative"]),
])
def test_invalid_parameters_fail_exit_initialization(fmu_paths, name, params, expected):
    host = _start(fmu_paths, name, params)
    try:
        with pytest.raises(FMICallException) as info:
            host.fmu.exitInitializationMode()
        assert info.value.function == "fmi2ExitInitializationMode"
        assert info.value.status == FATAL        # the issue asks for fmi2Error (3)
        errors = _errors(host)
        assert len(errors) == len(expected), errors          # one message per problem
        for text in expected:
            assert [e for e in errors if text in e], (text, errors)
        assert all(e.startswith(f"invalid {name.lower()} parameter ") for e in errors)
        # the instance refuses to step afterwards, and says why
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(0.0, 1e-3)
        assert "not initialized" in _errors(host)[-1]
        assert expected[0].split(" =")[0] in _errors(host)[-1]
    finally:
        host.close()


def test_outputs_in_initialization_mode_follow_the_parameters(fmu_paths):
    host = _start(fmu_paths, "Vehicle", {"x0": 50.0, "v": 5.0})
    try:
        assert host.get(["x[1]", "vx[1]"]) == [50.0, 5.0]
        host.set({"m_b": -1.0})                                 # invalid until exit
        assert all(math.isnan(v) for v in host.get(["x[1]", "F[1]"]))
        host.set({"m_b": 15280.0})
        host.fmu.exitInitializationMode()
        assert host.get(["x[1]"]) == [50.0]
    finally:
        host.close()


def test_parameter_change_after_initialization_is_refused(fmu_paths):
    host = Host(fmu_paths["Vehicle"], "v").start()
    try:
        with pytest.raises(FMICallException) as info:
            host.set({"v": 20.0})
        assert info.value.status == FATAL
        assert "parameter v is fixed after initialization" in _errors(host)[-1]
    finally:
        host.close()


@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_step_not_a_multiple_of_dt(fmu_paths, name):
    host = Host(fmu_paths[name], name.lower()).start()
    try:
        host.step(1e-3, 3)
        outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
        before = host.get(outs)
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(host.time, 1.5e-3)
        assert info.value.function == "fmi2DoStep"
        assert info.value.status == FATAL        # the issue asks for fmi2Error (3)
        msg = _errors(host)[-1]
        assert "communication step 0.0015 s" in msg and "dt = 0.001 s" in msg, msg
        assert host.get(outs) == before          # nothing was integrated
    finally:
        host.close()


@pytest.mark.parametrize("name, var, value", [
    ("Vehicle", "w[2]", math.nan), ("Vehicle", "wdot[4]", -math.inf),
    ("Pavement", "F[3]", math.inf), ("Pavement", "vx[1]", math.nan),
])
def test_non_finite_input(fmu_paths, name, var, value):
    host = Host(fmu_paths[name], name.lower()).start()
    try:
        host.step(1e-3, 2)
        host.set({var: value})
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(host.time, 1e-3)
        assert info.value.status == FATAL        # the issue asks for fmi2Error (3)
        msg = _errors(host)[-1]
        assert f"input {var} is not finite: {value!r}" in msg, msg
        assert "t = 0.002 s" in msg, msg
    finally:
        host.close()


def test_off_plate_is_discarded_at_the_last_good_point(fmu_paths):
    host = Host(fmu_paths["Pavement"], "pavement").start()
    try:
        host.set({**{f"F[{i}]": 1e4 for i in W}, "x[2]": 100.0})
        host.step(1e-3, 5)
        outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
        before = host.get(outs)
        host.set({"x[2]": -0.5})
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(host.time, 1e-3)
        assert info.value.function == "fmi2DoStep"
        assert info.value.status == DISCARD
        msg = host.messages("DISCARD")[-1]
        assert "tire 2 is off the plate" in msg and "(-0.5, 12.0) m" in msg, msg
        assert "t = 0.005 s" in msg, msg
        host.set({"x[2]": 100.0})
        assert host.get(outs) == before          # the step was not taken
        host.step(1e-3)                          # and the FMU can go on from there
    finally:
        host.close()


def test_communication_point_must_match_the_fmu_time(fmu_paths):
    host = Host(fmu_paths["Vehicle"], "v").start()
    try:
        with pytest.raises(FMICallException):
            host.fmu.doStep(0.5, 1e-3)
        assert "communication point 0.5 s does not match" in _errors(host)[-1]
    finally:
        host.close()
