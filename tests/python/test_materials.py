"""myoscale.mechanics.materials: SPEC.md §6 (HE-FD, HE-U, HOM-1(a)) and the Python interface."""
import numpy as np
import pytest
from scipy.optimize import brentq

import myoscale
from myoscale import InputError, InvertedConfigurationError
from myoscale.mechanics import materials as mat
from myoscale.mechanics import make_material, MaterialAssignment

F0 = np.array([[1.049, 0.037, 0.0056], [0.028, 1.056, 0.033], [0.027, 0.097, 1.040]])  # eq 6.10
FIBRE = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])
ALL_SETS = mat.list_named_sets()


def fd_errors(m, F, N, alpha, h=1e-6):
    """HE-FD: central differences of W (for P) and of P (for A), relative to the largest entry."""
    E = np.eye(9).reshape(9, 3, 3)
    Fs = np.concatenate([F[None], F + h * E, F - h * E])
    r = m.evaluate(Fs, N, alpha)
    P, A = r.P[0], r.A9[0]
    Pfd = ((r.W[1:10] - r.W[10:]) / (2 * h)).reshape(3, 3)
    Afd = ((r.P[1:10] - r.P[10:]) / (2 * h)).reshape(9, 9).T  # column 3k+L = dP/dF_kL
    return np.abs(P - Pfd).max() / np.abs(P).max(), np.abs(A - Afd).max() / np.abs(A).max()


def random_F(rng, amp=0.15):
    while True:
        F = np.eye(3) + rng.uniform(-amp, amp, (3, 3))
        if np.linalg.det(F) > 0.5:
            return F


def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# ------------------------------------------------------------------ HE-FD


@pytest.mark.parametrize("name", ALL_SETS)
def test_HE_FD_every_named_set_at_F0_and_random_F(name, rng):
    m = make_material(name)
    for F in [F0] + [random_F(rng) for _ in range(3)]:
        for alpha in (0.0, 0.7):
            eP, eA = fd_errors(m, F, FIBRE, alpha)
            assert eP <= 1e-6 and eA <= 1e-6, (name, eP, eA)


@pytest.mark.parametrize("lam_star", [0.3, 0.5, 0.8, 1.2, 1.5, 1.8])
@pytest.mark.parametrize("alpha", [0.0, 0.4, 1.0])
def test_HE_FD_blemker_muscle_in_every_branch_of_the_force_length_curves(lam_star, alpha, rng):
    # lambda* in: active 0 (<0.4), rising, plateau (passive 0 / exponential), falling (linear passive), 0 (>1.6)
    m = make_material("blemker_muscle")
    lam = 1.4 * lam_star
    M = np.outer(FIBRE, FIBRE)
    F = lam * M + (np.eye(3) - M) / np.sqrt(lam) + rng.uniform(-0.004, 0.004, (3, 3))
    eP, eA = fd_errors(m, F, FIBRE, alpha)
    assert eP <= 1e-6 and eA <= 1e-6


# ------------------------------------------------------------------ HE-U (SPEC §6.4)

UNIAXIAL = {
    "ct_soft": [-12.6338, -5.6649, 5.4738, 45.1453],
    "ct_medium": [-25.2677, -11.3297, 10.9476, 90.2906],
    "ct_stiff": [-50.5354, -22.6594, 21.8951, 180.5811],
    "ct_eq67": [-14.6783, -7.1167, 6.8884, 44.8503],
    "tendon": [-50.5930, -22.6708, 21.9133, 181.8986],
    "muscle_matrix_sec6_3": [-1.9060, -1.3639, 1.8110, 5.5666],
    "asymmetric_ct": [-3.6277, -2.4050, 6.8884, 44.8503],
}
STRETCHES = [0.85, 0.9, 1.1, 1.25]


def uniaxial_sigma11(m, lam):
    """Cauchy σ11 under uniaxial stress along e1 (= N), lateral stretch solved so that σ22 = σ33 = 0."""
    N = np.array([1.0, 0.0, 0.0])

    def sigma(t):  # Cauchy stress from the law's P: σ = P Fᵀ / J
        F = np.diag([lam, t, t])
        return m.stress(F, N, 0.0) @ F.T / np.linalg.det(F)

    t = brentq(lambda t: sigma(t)[1, 1], 0.5, 1.6, xtol=1e-14, rtol=1e-14)
    s = sigma(t)
    assert abs(s[2, 2]) < 1e-9 * abs(s[0, 0])  # transverse isotropy about the load: σ33 = σ22
    return s[0, 0]


@pytest.mark.parametrize("name", list(UNIAXIAL))
def test_HE_U_uniaxial_cauchy_stress_table(name):
    m = make_material(name)
    got = [uniaxial_sigma11(m, lam) for lam in STRETCHES]
    np.testing.assert_allclose(got, UNIAXIAL[name], rtol=1e-4)


def test_HE_U_asymmetric_ct_softer_in_fibre_compression():
    asym, ct67 = make_material("asymmetric_ct"), make_material("ct_eq67")
    assert uniaxial_sigma11(asym, 0.95) == pytest.approx(-1.1985, rel=1e-4)
    assert uniaxial_sigma11(ct67, 0.95) == pytest.approx(-3.0881, rel=1e-4)


BLEMKER = {  # lambda_bar: sigma_fibre at alpha = 1 (alpha = 0)
    0.7: (1.35, 0.0), 0.84: (6.48, 0.0), 0.9: (9.44606, 0.0), 1.0: (14.43149, 0.0), 1.1: (19.24198, 0.0),
    1.25: (25.55576, 0.0), 1.4: (30.0, 0.0), 1.6: (34.17369, 2.68681), 1.96: (42.44773, 27.32773),
    2.1: (54.13932, 50.08932),
}


@pytest.mark.parametrize("alpha_index", [0, 1])
def test_HE_U_blemker_fibre_stress_table_through_the_law(alpha_index):
    # At J = 1 with N = e3, sigma(fibre law) - sigma(matrix alone) = sigma_fibre (N⊗N - I/3) (SPEC §6.2, §6.3(d)).
    alpha = (1.0, 0.0)[alpha_index]
    muscle, matrix = make_material("blemker_muscle"), make_material("muscle_matrix_table3_1")
    lb = np.array(list(BLEMKER))
    F = np.zeros((lb.size, 3, 3))
    F[:, 0, 0] = F[:, 1, 1] = 1 / np.sqrt(lb)
    F[:, 2, 2] = lb
    ds = muscle.evaluate(F, [0, 0, 1], alpha).sigma - matrix.evaluate(F, None, None).sigma
    expected = np.array([v[alpha_index] for v in BLEMKER.values()])
    np.testing.assert_allclose(ds[:, 2, 2] - ds[:, 0, 0], expected, rtol=1e-4, atol=1e-12)
    np.testing.assert_allclose(ds[:, 0, 0], ds[:, 1, 1], atol=1e-10)


@pytest.mark.parametrize("name", ALL_SETS)
def test_HE_U_stress_free_reference_state(name):
    r = make_material(name).evaluate(np.eye(3), FIBRE, 0.0)
    assert np.abs(r.P).max() < 1e-12 and abs(r.W) < 1e-12


@pytest.mark.parametrize("name", ALL_SETS)
def test_HE_U_frame_indifference(name, rng):
    m = make_material(name)
    F = np.stack([F0] + [random_F(rng, 0.2) for _ in range(4)])
    Q = np.stack([rotation(rng) for _ in range(5)])
    r, rq = m.evaluate(F, FIBRE, 0.5), m.evaluate(Q @ F, FIBRE, 0.5)
    scale = np.abs(r.P).max()
    np.testing.assert_allclose(rq.P, Q @ r.P, atol=1e-12 * scale)
    np.testing.assert_allclose(rq.sigma, Q @ r.sigma @ Q.transpose(0, 2, 1), atol=1e-12 * scale)
    np.testing.assert_allclose(rq.A, np.einsum("pia,pkb,paJbL->piJkL", Q, Q, r.A), atol=1e-11 * np.abs(r.A).max())


def test_HE_U_guccione_reference_P_at_F0_converted_from_kPa():
    Pref_kPa = np.array([[162.44890, -3.83510, -3.63750], [-5.24728, 161.20319, -14.54614],
                         [-0.48485, -4.74777, 163.46252]])
    m = make_material("guccione")  # C_g = 2 kPa = 0.2 N/cm^2, K = 10^3 kPa = 100 N/cm^2
    assert m.parameters == {"C_g": 0.2, "b_f": 8.0, "b_t": 2.0, "b_fs": 4.0, "K": 100.0}
    P = m.stress(F0, [1, 0, 0])
    # printed to 1e-5 kPa: agreement to every printed digit
    np.testing.assert_allclose(P, 0.1 * Pref_kPa, rtol=0, atol=0.1 * 0.5e-5)


# ------------------------------------------------------------------ HOM-1(a)

def _printed(value, ref, decimals):
    """1e-8 relative, or half a unit of the last printed decimal when SPEC's 8 digits are coarser."""
    return abs(value - ref) <= max(1e-8 * abs(ref), 0.5 * 10.0 ** -decimals)


def test_HOM_1_a_ct_eq67_material_values_at_F0():
    r = make_material("ct_eq67").evaluate(F0)
    P, A = r.P, r.A
    checks = [(P[0, 0], 161.44393, 5), (P[1, 1], 161.04342, 5), (P[2, 2], 162.75691, 5), (P[1, 2], -12.239345, 6),
              (A[0, 0, 0, 0], 1226.1719, 4), (A[2, 2, 2, 2], 1252.6582, 4), (A[0, 1, 0, 1], 21.917592, 6),
              (A[0, 1, 1, 0], -131.19941, 5)]
    for value, ref, dec in checks:
        assert _printed(value, ref, dec), (value, ref)


def test_HOM_1_a_passive_muscle_K500_material_values_at_F0():
    r = make_material("muscle_matrix_sec6_3").evaluate(F0)
    for value, ref, dec in [(r.P[0, 0], 80.677499, 6), (r.P[2, 2], 81.526048, 6), (r.A[0, 0, 0, 0], 606.14911, 5)]:
        assert _printed(value, ref, dec), (value, ref)


# ------------------------------------------------------------------ registry


def test_registry_lists_laws_with_declared_parameters():
    # the registry is the list (no test pins it): every law is a registered parameter table
    assert set(mat.list_laws()) >= {"reduced_polynomial", "mooney_rivlin", "muscle_matrix", "blemker_muscle",
                                    "asymmetric_ct", "guccione"}
    assert set(mat.list_laws()) <= set(myoscale.parameters.models())
    info = mat.law_info("blemker_muscle")
    assert info.uses_fibre and info.uses_activation
    sm = info.parameter("sigma_max")
    assert (sm.unit, sm.default, sm.lower, sm.lower_inclusive) == ("N/cm^2", 30.0, 0.0, True)
    assert "6.3(d)" in sm.source
    assert info.parameter("K").required and info.parameter("lambda_ofl").range == "(0, inf)"
    for law in mat.list_laws():
        for p in mat.law_info(law).parameters:
            assert p.unit and p.source and p.description
    with pytest.raises(InputError, match="has no parameter"):
        info.parameter("C30")


def test_registry_named_sets_cover_spec_6_3():
    sets = mat.named_sets()
    assert set(ALL_SETS) >= {"tendon", "ct_soft", "ct_medium", "ct_stiff", "ct_eq67", "rubber_5_3",
                             "mooney_rivlin_beam", "muscle_matrix_table3_1", "muscle_matrix_table6_2",
                             "muscle_matrix_sec6_3", "blemker_muscle", "asymmetric_ct", "guccione"}
    assert sets["muscle_matrix_table3_1"].values["K"] == 5e3
    assert sets["muscle_matrix_table6_2"].values["K"] == 1e3
    assert sets["tendon"].values == {"C10": 30.0, "C20": 80.0, "C30": 800.0, "K": 5e5}
    assert sets["rubber_5_3"].values["C20"] == -0.031
    for s in sets.values():
        m = make_material(s.name)
        assert m.law == s.law and m.parameters == s.values


def test_make_material_from_law_and_parameters_equals_named_set():
    a = make_material("reduced_polynomial", {"C10": 10, "C20": 20, "C30": 200, "K": 1e3})
    b = make_material("ct_eq67")
    np.testing.assert_array_equal(a.evaluate(F0).A, b.evaluate(F0).A)
    c = make_material("ct_eq67", {"K": 2e3})
    assert c.bulk_modulus == 2e3 and c.parameters["C10"] == 10
    d = make_material("muscle_matrix", {"C10": 6.43, "C01": -3.80, "K": 500})  # C20.. default 0
    assert d.parameters["C20"] == 0.0 and d.shear_modulus == pytest.approx(5.26)


def test_small_strain_moduli():
    assert make_material("muscle_matrix_sec6_3").shear_modulus == pytest.approx(5.26)
    assert make_material("mooney_rivlin_beam").shear_modulus == pytest.approx(40.0)
    assert make_material("tendon").bulk_modulus == 5e5
    g = 1e-7
    F = np.eye(3)
    F[0, 1] = g
    for name in ("ct_soft", "rubber_5_3", "muscle_matrix_sec6_3", "blemker_muscle", "asymmetric_ct"):
        m = make_material(name)
        assert m.stress(F, [0, 0, 1], 0.0)[0, 1] / g == pytest.approx(m.shear_modulus, rel=1e-5)
    assert make_material("guccione").shear_modulus == pytest.approx(0.5 * 0.2 * 4.0)


@pytest.mark.parametrize(
    "name, params, match",
    [
        ("neo_hooke", None, "unknown material 'neo_hooke'"),
        ("reduced_polynomial", {"C10": 1.0}, r"missing required parameter\(s\): K"),
        ("reduced_polynomial", {"C10": 1.0, "K": 1.0, "C40": 2.0}, "unknown parameter 'C40'"),
        ("reduced_polynomial", {"C10": 1.0, "K": 0.0}, r"reduced_polynomial\.K = 0 N/cm\^2 is outside \(0, inf\)"),
        ("tendon", {"K": -5.0}, r"reduced_polynomial\.K = -5"),
        ("reduced_polynomial", {"C10": -1.0, "K": 1.0}, "shear modulus 2\\*C10"),
        ("muscle_matrix", {"C10": 3.0, "C01": -3.0, "K": 1.0}, r"2\*\(C10 \+ C01\) must be > 0"),
        ("mooney_rivlin", {"C10": 1.0, "C01": -2.0, "K": 1.0}, "shear modulus"),
        ("guccione", {"C_g": 0.0}, r"guccione\.C_g = "),
        ("guccione", {"b_f": -1.0}, r"guccione\.b_f = "),
        ("guccione", {"b_t": 0.0}, r"guccione\.b_t = "),
        ("guccione", {"b_fs": 0.0}, r"guccione\.b_fs = "),
        ("blemker_muscle", {"sigma_max": -1.0}, r"blemker_muscle\.sigma_max = -1"),
        ("blemker_muscle", {"lambda_ofl": 0.0}, r"blemker_muscle\.lambda_ofl = 0"),
        ("asymmetric_ct", {"A10_1": 0.0}, "shear modulus"),
        ("tendon", {"K": float("nan")}, r"reduced_polynomial\.K = nan"),
        ("tendon", {"K": "stiff"}, r"reduced_polynomial\.K must be a number"),
    ],
)
def test_bad_parameters_raise_clear_input_errors(name, params, match):
    with pytest.raises(InputError, match=match):
        make_material(name, params)


def test_bad_parameter_container_and_name():
    with pytest.raises(InputError, match="mapping"):
        make_material("tendon", [("K", 1.0)])
    with pytest.raises(InputError, match="must be a string"):
        make_material(3)
    with pytest.raises(InputError, match="unknown material law"):
        mat.law_info("rubber")


# ------------------------------------------------------------------ bad input


def test_inverted_configuration_is_a_typed_error_a_solver_can_catch():
    m = make_material("ct_soft")
    F = np.stack([np.eye(3), np.diag([1.0, 1.0, -0.2]), np.diag([1.0, -1.0, 1.0])])
    with pytest.raises(InvertedConfigurationError, match="at point 1"):
        m.evaluate(F)
    with pytest.raises(myoscale.SolverError):
        m.evaluate(np.zeros((3, 3)))


def test_non_finite_F_and_bad_shapes():
    m = make_material("blemker_muscle")
    F = F0.copy()
    F[1, 2] = np.inf
    with pytest.raises(InputError, match="non-finite"):
        m.evaluate(F, FIBRE, 0.5)
    with pytest.raises(InputError, match=r"shape \(3, 3\) or \(n, 3, 3\)"):
        m.evaluate(np.eye(2), FIBRE)
    with pytest.raises(InputError, match="fibres must have shape"):
        m.evaluate(np.stack([F0, F0]), np.ones((3, 3)))
    with pytest.raises(InputError, match="activation must be a scalar"):
        m.evaluate(np.stack([F0, F0]), FIBRE, [0.1, 0.2, 0.3])


def test_zero_length_fibre_and_missing_fibres():
    m = make_material("guccione")
    with pytest.raises(InputError, match="zero length"):
        m.evaluate(np.stack([F0, F0]), [[1, 0, 0], [0, 0, 0]])
    with pytest.raises(InputError, match="needs fibre"):
        m.evaluate(F0)
    # a non-unit fibre is normalised
    np.testing.assert_allclose(m.stress(F0, [2, 0, 0]), m.stress(F0, [1, 0, 0]), rtol=1e-14)


@pytest.mark.parametrize("alpha", [-0.01, 1.01, np.nan])
def test_activation_outside_unit_interval(alpha):
    m = make_material("blemker_muscle")
    with pytest.raises(InputError, match="activation"):
        m.evaluate(F0, FIBRE, alpha)


def test_activation_checked_in_core_too():
    core = make_material("blemker_muscle")._core
    with pytest.raises(InputError, match=r"alpha must lie in \[0, 1\] at point 0"):
        core.evaluate(F0[None], FIBRE[None], np.array([2.0]), True)


# ------------------------------------------------------------------ evaluation and labels


def test_single_point_and_batch_agree_and_tangent_optional(rng):
    m = make_material("blemker_muscle")
    F = np.stack([random_F(rng) for _ in range(6)])
    a = np.linspace(0, 1, 6)
    r = m.evaluate(F, FIBRE, a)
    r3 = m.evaluate(F[3], FIBRE, a[3])
    np.testing.assert_allclose(r3.P, r.P[3], rtol=1e-15)
    np.testing.assert_allclose(r3.A, r.A[3], rtol=1e-15)
    assert r.A9.shape == (6, 9, 9) and r.A9[2, 3 * 1 + 2, 3 * 0 + 1] == r.A[2, 1, 2, 0, 1]
    np.testing.assert_allclose(r.sigma, r.P @ F.transpose(0, 2, 1) / np.linalg.det(F)[:, None, None], rtol=1e-12)
    rn = m.evaluate(F, FIBRE, a, tangent=False)
    assert rn.A is None and np.array_equal(rn.P, r.P) and np.array_equal(rn.W, r.W)
    rp = m.evaluate(F, FIBRE, a, extras=False)  # what an assembly loop needs: P and A only
    assert rp.S is None and rp.sigma is None and rp.W is None
    assert np.array_equal(rp.P, r.P) and np.array_equal(rp.A, r.A)
    r1 = m.evaluate(F[0], FIBRE, a[0], extras=False)
    assert r1.W is None and r1.P.shape == (3, 3) and r1.A.shape == (3, 3, 3, 3)


def test_material_assignment_evaluates_each_label_with_its_law(rng):
    assign = MaterialAssignment({1: "blemker_muscle", 2: ("reduced_polynomial", {"C10": 15, "C20": 40, "C30": 400,
                                                                                  "K": 2.5e4})})
    assign.assign(5, make_material("guccione"))
    n = 30
    labels = rng.choice([1, 2, 5], n)
    F = np.stack([random_F(rng, 0.1) for _ in range(n)])
    N = rng.normal(size=(n, 3))
    a = rng.uniform(0, 1, n)
    r = assign.evaluate(labels, F, N, a)
    for lab in (1, 2, 5):
        sel = labels == lab
        ref = assign[lab].evaluate(F[sel], N[sel], a[sel])
        np.testing.assert_array_equal(r.P[sel], ref.P)
        np.testing.assert_array_equal(r.A[sel], ref.A)
    assert assign.labels == [1, 2, 5]
    assert assign.max_bulk_modulus == 2.5e4 and assign.max_shear_modulus == 30.0
    with pytest.raises(InputError, match="no material assigned to label 4"):
        assign.evaluate(np.where(labels == 5, 4, labels), F, N, a)
    with pytest.raises(InputError, match="needs fibres"):
        assign.evaluate(labels, F)
    with pytest.raises(InputError, match="labels must be integers"):
        assign.evaluate(labels.astype(float), F, N, a)
    with pytest.raises(InputError, match="no material assigned"):
        assign[9]
    with pytest.raises(InputError, match="must be a Material"):
        assign.assign(3, 42)


def test_material_properties_info_repr_and_threads(rng):
    m = make_material("blemker_muscle", {"sigma_max": 20.0})
    assert m.name == "blemker_muscle" and m.law == "blemker_muscle"
    assert m.info is mat.law_info("blemker_muscle") and m.uses_fibre and m.uses_activation
    assert m.parameters["sigma_max"] == 20.0 and "sigma_max=20" in repr(m)
    assert not make_material("tendon").uses_fibre
    F = np.stack([random_F(rng) for _ in range(50)])
    a = rng.uniform(0, 1, 50)
    np.testing.assert_array_equal(m.evaluate(F, FIBRE, a, threads=1).A, m.evaluate(F, FIBRE, a).A)
    with pytest.raises(InputError, match="threads"):
        m.evaluate(F, FIBRE, a, threads=0)
    # sigma_max scales the active fibre stress linearly (α = 1, λ̄ on the plateau, passive part zero)
    F1 = np.diag([1 / np.sqrt(1.2), 1 / np.sqrt(1.2), 1.2])
    m30, matrix = make_material("blemker_muscle"), make_material("muscle_matrix_table3_1")
    d20 = m.evaluate(F1, [0, 0, 1], 1.0).sigma - matrix.evaluate(F1).sigma
    d30 = m30.evaluate(F1, [0, 0, 1], 1.0).sigma - matrix.evaluate(F1).sigma
    np.testing.assert_allclose(d20 * 1.5, d30, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("end", [np.diag([0.7, 0.7, 2.6]), np.diag([1.2, 1.2, 0.45])])
def test_energy_is_consistent_with_the_stress_along_a_path(end):
    # W(F(1)) - W(F(0)) = ∫ P : dF along F(t) = I + t (Fend - I); the two paths sweep λ* = λ̄/λ_ofl from
    # 1/1.4 up to 1.7 (every active branch, exponential and linear passive) and down to 0.4.
    m = make_material("blemker_muscle")
    t = np.linspace(0.0, 1.0, 4001)
    Fend = end + 0.02 * F0
    F = np.eye(3) + t[:, None, None] * (Fend - np.eye(3))
    r = m.evaluate(F, [0, 0, 1], 1.0, tangent=False)
    power = np.einsum("pij,ij->p", r.P, Fend - np.eye(3))
    work = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))
    assert work == pytest.approx(r.W[-1] - r.W[0], rel=1e-6)


# ------------------------------------------------------------------ one table per law (issue #11)


def test_every_law_is_a_parameters_model_and_sets_round_trip():
    for law in mat.list_laws():
        info = mat.law_info(law)
        assert [p.name for p in myoscale.parameters.parameter_info(law)] == list(info.parameter_names)
    for s in mat.named_sets().values():
        p = myoscale.Parameters(s.law, set=s.name)
        assert p.as_dict() == s.values
        m = make_material(p)
        np.testing.assert_array_equal(m.evaluate(F0, FIBRE, 0.3).A, make_material(s.name).evaluate(F0, FIBRE, 0.3).A)


def test_make_material_accepts_parameters_and_overrides():
    p = myoscale.Parameters("blemker_muscle", set="blemker_muscle_table6_2", sigma_max=20.0)
    m = make_material(p)
    assert m.law == "blemker_muscle" and m.parameters["sigma_max"] == 20.0 and m.bulk_modulus == 1e3
    assert make_material("blemker_muscle", sigma_max=20.0).parameters["sigma_max"] == 20.0
    with pytest.raises(InputError, match=r"blemker_muscle\.sigma_max = -1"):
        myoscale.Parameters("blemker_muscle", set="blemker_muscle", sigma_max=-1.0)
    with pytest.raises(InputError, match="no separate parameters"):
        make_material(p, {"K": 1.0})


def test_neo_hookean_closed_form(rng):
    m = make_material("neo_hookean", {"mu": 3.0, "lambda": 20.0})
    assert m.shear_modulus == 3.0 and m.bulk_modulus == pytest.approx(22.0)
    F = np.stack([F0] + [random_F(rng, 0.2) for _ in range(4)])
    r = m.evaluate(F)
    J = np.linalg.det(F)
    Fit = np.linalg.inv(F).transpose(0, 2, 1)
    P = 3.0 * (F - Fit) + 20.0 * np.log(J)[:, None, None] * Fit
    np.testing.assert_allclose(r.P, P, rtol=1e-12, atol=1e-12)
    W = 1.5 * (np.einsum("pij,pij->p", F, F) - 3) - 3.0 * np.log(J) + 10.0 * np.log(J) ** 2
    np.testing.assert_allclose(r.W, W, rtol=1e-12, atol=1e-12)
    for Fp in F:
        eP, eA = fd_errors(m, Fp, None, None)
        assert eP <= 1e-6 and eA <= 1e-6
