"""Representative small runs of every model, for the bit-identity regression
test (issue #11: "results stay bit-identical" through refactors).

``cases(old_api=False)`` returns name -> array. The golden file
``data/golden_results.npz`` was written by ``python tests/python/_golden_cases.py
OUT.npz --old-api`` against the build of the last main before the one-pattern
refactor (commit dec7453), so the test compares today's numbers with the
numbers from before; regenerate it (without --old-api) only when a change of
results is intended, and say so in the commit.
"""
from __future__ import annotations

import sys

import numpy as np


def cases(old_api: bool = False) -> dict:
    from myoscale import chemistry, crossbridge, mechanics, meshfree
    from myoscale.excitation import fitzhugh_nagumo as fhn
    from myoscale.excitation import hodgkin_huxley as hh
    from myoscale.mechanics import MechanicsModel, NewtonOptions, Pressure, Traction, fixed

    out = {}
    stim = ({"stim_current": -800.0, "stim_duration": 0.1} if old_api
            else {"stimulus_current": -800.0, "stimulus_duration": 0.1})
    for scheme, dt in (("ftcs", 0.001), ("pc", 0.02), ("btcs", 0.02)):
        r = fhn.solve_cable("S1", length=10.0, dx=0.05, dt=dt, t_end=4.0, scheme=scheme, probe_x=[2.0, 5.0], **stim)
        out[f"fhn_{scheme}_probe_v"] = np.asarray(r.probe_v)
    r = hh.solve_cable(length=1.0, dx=0.02, dt=0.02, t_end=3.0, arrival_positions=[0.5])
    out["hh_final_V"] = np.asarray(r.final_V if hasattr(r, "final_V") else r.final_state.V)
    out["hh_peak_V"] = np.asarray([r.peak_V])

    ca = chemistry.simulate_calcium([np.arange(0.0, 0.2, 0.025), np.arange(0.01, 0.2, 0.05)], t_end=0.2, dt=0.001,
                                    record_every=10)
    out["calcium_ca"] = np.asarray(ca.calcium)
    hx = crossbridge.solve_ftfs(0.2, 0.002, 0.3, alpha=0.6, record_every=50)
    out["huxley_ftfs_force"] = np.asarray(hx.force)
    cl = crossbridge.solve_characteristic(0.2, 0.004, 0.3)
    out["huxley_cl_force"] = np.asarray(cl.force)

    rng = np.random.default_rng(7)
    F = np.eye(3) + rng.uniform(-0.15, 0.15, (6, 3, 3))
    N = rng.normal(size=(6, 3))
    sets = ["tendon", "ct_soft", "rubber_5_3", "mooney_rivlin_beam", "muscle_matrix_table3_1", "blemker_muscle",
            "asymmetric_ct", "guccione"]
    for name in sets:
        resp = mechanics.make_material(name).evaluate(F, fibres=N, activation=np.full(6, 0.4))
        out[f"material_{name}_P"] = np.asarray(resp.P)
        out[f"material_{name}_A"] = np.asarray(resp.A)

    nodes = meshfree.grid_nodes((6, 4, 3), 0.5)
    rk = meshfree.RKApproximation(nodes)
    sf = rk.shape_functions(rng.uniform(0.1, 2.4, (20, 3)) * [1.0, 0.6, 0.4])
    out["rk_psi"] = sf.psi.toarray()
    g = meshfree.smoothed_gradients(rk, meshfree.box_cells(nodes))
    out["scni_grad"] = np.stack([c.toarray() for c in g.grad])

    bar = MechanicsModel(meshfree.grid_nodes((7, 3, 3), 0.5), "rubber_5_3")
    res = bar.solve([fixed(lambda x: np.isclose(x[:, 0], 0.0), "clamp")],
                    tractions=[Traction(lambda x: np.isclose(x[:, 0], 3.0), (0.1, 0.02, 0.0))],
                    pressures=[Pressure(lambda x: np.isclose(x[:, 2], 1.0), 0.01)],
                    options=NewtonOptions(load_steps=2))
    out["mechanics_u"] = np.asarray(res.u)
    out["mechanics_reaction"] = np.asarray(res.reactions["clamp"])
    return out


if __name__ == "__main__":
    np.savez_compressed(sys.argv[1], **cases(old_api="--old-api" in sys.argv))
