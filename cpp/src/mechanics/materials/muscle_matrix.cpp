// SPEC.md §6.3(c): quadratic muscle matrix W̄ = Σ_{1≤i+j≤2} Cij (Ī1−3)^i (Ī2−3)^j (eq 3.54).
#include "myoscale/mechanics/materials/muscle_matrix.hpp"

namespace myoscale::mechanics {

ParameterValues muscle_matrix_table_values(double K) {
    // Tables 3-1 and 6-2, SPEC.md §6.3(c).
    return {{"C10", 6.43}, {"C01", -3.80}, {"C20", 0.94}, {"C11", -0.43e-2}, {"C02", 0.5e-3}, {"K", K}};
}

const StructTable<MuscleMatrix::Parameters>& MuscleMatrix::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const std::string sets = "the named sets muscle_matrix_table3_1, muscle_matrix_table6_2, muscle_matrix_sec6_3";
        StructTable<Parameters> t("muscle_matrix",
                                  "Quadratic muscle matrix (passive, isotropic): sum_{1<=i+j<=2} Cij (I1b-3)^i "
                                  "(I2b-3)^j + (K/2)(J-1)^2",
                                  "SPEC.md 6.3(c); eq 3.54; Tables 3-1, 6-2");
        add_muscle_matrix_parameters(t, sets);
        t.add_required(&Parameters::K, "K", stress_unit(), "bulk modulus of U = (K/2)(J - 1)^2",
                       "SPEC.md 6.3(c) table of K", greater_than(0.0), sets)
            .with_set("muscle_matrix_table3_1", "passive muscle matrix, component scale (chapter 7)",
                      "Table 3-1; SPEC.md 6.3(c)", muscle_matrix_table_values(5.0e3))
            .with_set("muscle_matrix_table6_2", "passive muscle matrix of the 6.2 RVE", "Table 6-2; SPEC.md 6.3(c)",
                      muscle_matrix_table_values(1.0e3))
            .with_set("muscle_matrix_sec6_3", "passive muscle of 6.3 (HOM-1, HE-U: K = 500)",
                      "SPEC.md 6.3(c), 6.4, 10", muscle_matrix_table_values(5.0e2));
        return t;
    }();
    return table;
}

MuscleMatrix::MuscleMatrix(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*(C10 + C01)", shear_modulus());
}

IsochoricEnergy MuscleMatrix::isochoric(const Kinematics& k, double) const {
    return polynomial_energy(polynomial_of(p_), k.Ib1, k.Ib2);
}

LawSpec muscle_matrix_law() { return law_spec<MuscleMatrix>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
