"""Bad input to every public callable of myoscale.excitation (issue #10):
a typed myoscale error whose message names the argument."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale.excitation import fitzhugh_nagumo as fhn
from myoscale.excitation import hodgkin_huxley as hh

from _bad_input import Case, run_case

F = "myoscale.excitation.fitzhugh_nagumo."
H = "myoscale.excitation.hodgkin_huxley."
X = np.arange(11) * 0.1
CABLE = dict(length=1.0, dx=0.1, dt=0.01, t_end=0.1)
HH_CABLE = dict(length=1.0, dx=0.05, dt=0.01, t_end=1.0)

CASES = [
    # --- FitzHugh-Nagumo
    Case(F + "FhnParameters", lambda: fhn.FhnParameters(c5=0.0), InputError, r"fhn\.c5", "c5 out of range"),
    Case(F + "FhnParameters", lambda: fhn.FhnParameters(c1="1"), InputError, "c1", "string"),
    Case(F + "FhnParameters", lambda: fhn.FhnParameters(c9=1.0), InputError, "c9", "unknown name"),
    Case(F + "parameter_set", lambda: fhn.parameter_set("S9"), InputError, "S9"),
    Case(F + "parameter_set", lambda: fhn.parameter_set(3), InputError, "name", "not a string"),
    Case(F + "reaction", lambda: fhn.reaction(np.zeros(3), np.zeros(4)), InputError, r"v.*w", "shapes"),
    Case(F + "reaction", lambda: fhn.reaction("a", 0.0), InputError, "v", "string"),
    Case(F + "reaction", lambda: fhn.reaction(0.0, np.nan), InputError, "w", "nan"),
    Case(F + "reaction_derivative", lambda: fhn.reaction_derivative([np.inf]), InputError, "v", "inf"),
    Case(F + "rest_state", lambda: fhn.rest_state(42), InputError, "params", "wrong type"),
    Case(F + "rest_state", lambda: fhn.rest_state({"c3": -1.0}), InputError, r"fhn\.c3", "mapping out of range"),
    Case(F + "rest_state", lambda: fhn.rest_state(myoscale.Parameters("hh")), InputError, "hh", "other model"),
    Case(F + "frozen_roots", lambda: fhn.frozen_roots("S1", w_frozen=np.inf), InputError, "w_frozen"),
    Case(F + "front_speed_frozen", lambda: fhn.front_speed_frozen("S1", w_frozen="x"), InputError, "w_frozen"),
    Case(F + "heat_equation_dt", lambda: fhn.heat_equation_dt(-1.0), InputError, "dx"),
    Case(F + "max_abs_reaction_derivative", lambda: fhn.max_abs_reaction_derivative("S1", (1.0, 0.0)),
         InputError, "v_range", "reversed"),
    Case(F + "max_abs_reaction_derivative", lambda: fhn.max_abs_reaction_derivative("S1", "ab"),
         InputError, "v_range", "string"),
    Case(F + "ftcs_stability_bound", lambda: fhn.ftcs_stability_bound(np.nan), InputError, "dx"),
    Case(F + "btcs_min_eigenvalue", lambda: fhn.btcs_min_eigenvalue(np.zeros((2, 2)), 0.1, 0.1),
         InputError, "v_nodes", "2D"),
    Case(F + "btcs_min_eigenvalue", lambda: fhn.btcs_min_eigenvalue(np.zeros(5), -0.1, 0.1), InputError, "dt"),
    Case(F + "front_test_initial_state", lambda: fhn.front_test_initial_state("abc"), InputError, "x"),
    Case(F + "front_test_initial_state", lambda: fhn.front_test_initial_state(X, x_front=np.nan), InputError,
         "x_front"),
    Case(F + "front_position", lambda: fhn.front_position(X, np.zeros(10)), InputError, "v", "shape"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **dict(CABLE, dx="0.1")), InputError, "dx", "string"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **dict(CABLE, length=1e10, dx=1e-2)),
         MemoryBudgetError, "memory budget", "1e12 nodes"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **dict(CABLE, t_end=1e12), probe_x=[0.5]),
         MemoryBudgetError, "probes", "1e14 steps with a probe"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **dict(CABLE, t_end=1e30)), InputError, "t_end",
         "step count"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, stimulus_current=1e300), InputError,
         "stimulus_current", "absurd stimulus"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, stimulus_duration=-1.0), InputError,
         "stimulus_duration"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, frozen_w="yes"), InputError, "frozen_w"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, scheme=3), InputError, "scheme"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, progress=5), InputError, "progress"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, max_iterations=-2), InputError,
         "max_iterations"),
    Case(F + "solve_cable", lambda: fhn.solve_cable("S1", **CABLE, snapshot_times=["a"]), InputError,
         "snapshot_times"),
    Case(F + "reaction_only", lambda: fhn.reaction_only("0.6"), InputError, "v0", "string"),
    Case(F + "reaction_only", lambda: fhn.reaction_only(0.6, t_end=1e18), MemoryBudgetError, "t_end",
         "huge t_end"),
    Case(F + "reaction_only", lambda: fhn.reaction_only(0.6, max_step=0.1), InputError, "max_step"),
    Case(F + "firing_threshold", lambda: fhn.firing_threshold("S2", tol=0.0), InputError, "tol"),
    Case(F + "firing_threshold", lambda: fhn.firing_threshold("S2", v_fires=0.65, v_silent=0.7), InputError,
         "v_fires", "bracket"),
    # --- Hodgkin-Huxley
    Case(H + "HhParameters", lambda: hh.HhParameters(C=0.0), InputError, r"hh\.C", "C out of range"),
    Case(H + "HhParameters", lambda: hh.HhParameters(g_K="36"), InputError, "g_K", "string"),
    Case(H + "rates", lambda: hh.rates("a"), InputError, "V", "string"),
    Case(H + "rates", lambda: hh.rates([np.nan]), InputError, "V", "nan"),
    *[Case(H + f, (lambda f=f: getattr(hh, f)(np.array(["x"]))), InputError, "V", "string")
      for f in ("alpha_n", "beta_n", "alpha_m", "beta_m", "alpha_h", "beta_h")],
    Case(H + "gate_equilibrium", lambda: hh.gate_equilibrium([np.inf]), InputError, "V"),
    Case(H + "ionic_current", lambda: hh.ionic_current(0.0, [0.1, 0.2], 0.1, 0.1), InputError, "n", "shape"),
    Case(H + "ionic_current", lambda: hh.ionic_current(0.0, 0.3, 0.05, 0.6, params={"g_Na": -1.0}), InputError,
         r"hh\.g_Na"),
    Case(H + "resting_current", lambda: hh.resting_current("squid"), InputError, "squid", "unknown set"),
    Case(H + "resting_state", lambda: hh.resting_state(1), InputError, "nodes"),
    Case(H + "resting_state", lambda: hh.resting_state(2.5), InputError, "nodes", "float"),
    Case(H + "cable_step", lambda: hh.cable_step(hh.resting_state(5), dx=0.0, dt=0.01), InputError, "dx"),
    Case(H + "cable_step", lambda: hh.cable_step(hh.resting_state(5), dx=0.01, dt=0.01, tol="1e-8"), InputError,
         "tol"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**HH_CABLE, stimulus_current=1e300), InputError,
         "stimulus_current", "absurd stimulus"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**dict(HH_CABLE, dx="0.05")), InputError, "dx", "string"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**dict(HH_CABLE, t_end=1e12)), MemoryBudgetError,
         "memory budget", "1e14 steps"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**dict(HH_CABLE, length=1e10, dx=1e-3)), MemoryBudgetError,
         "memory budget", "1e13 nodes"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**HH_CABLE, params=3.0), InputError, "params"),
    Case(H + "solve_cable", lambda: hh.solve_cable(**HH_CABLE, progress="no"), InputError, "progress"),
]

EXEMPT = {
    F + "CableResult": "result container built by solve_cable",
    F + "ReactionResult": "result container built by reaction_only",
    H + "GateRates": "named tuple of rate arrays returned by rates",
    H + "CableState": "named tuple of the cable state (arrays are checked where it is used: cable_step)",
    H + "HodgkinHuxleyCableResult": "result container built by solve_cable",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
