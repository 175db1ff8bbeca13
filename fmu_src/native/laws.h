/*
 * The bearing-law registry's C side (fmu_src/laws.py declares the laws; the generated
 * law_table.h holds their codes, names, families and parameter checks as data). Each law is
 * one Law entry of function pointers, in the shape of OpenSees' UniaxialMaterial, and the
 * steppers of bearings.c call a law only through it:
 *
 * - Newmark-beta (every law): set_trial = setTrial + getStress + getTangent (the force, the
 *   tangent and the trial x_p at x_b from the committed x_b0 and x_p), commit = the step's
 *   dissipated energy and slip state. A revert is not writing the step: the committed state
 *   lives in the FMU's outputs (bearing.plastic_displacement, .slip_state,
 *   .dissipated_energy), so FMU state get/set carries it with the others.
 * - the exact integrator, per family: an EPP law's element (k_lin, k_p, F_p: a linear spring
 *   in parallel with an elastic-perfectly-plastic element, k_p infinite a rigid stick), whose
 *   events bearings.c locates; a smooth law's phi (Phi and dPhi/dz of z' = v_b Phi), which it
 *   integrates by RK4.
 *
 * A new law of a known family: its element (or its constants and phi) and one entry in
 * laws.c's table, with its class in laws.py.
 */
#ifndef ISOFMU_LAWS_H
#define ISOFMU_LAWS_H

#include <stddef.h>

#include "law_table.h"

typedef struct Law Law;

/* One law on one parameter set (laws.py's material(p)). */
typedef struct {
    const Law *law;
    LawFamily family;        /* law_table.h's */
    double k_lin, k_p, f_p;  /* the linear spring and the EPP element (epp family) */
    /* smooth family: F_h = k_h z, z' = v_b Phi(z); z's bound z_max, A = Phi(0) and the
     * sharpness n (the stepper's refinement); Bouc-Wen's yield displacement, beta, gamma */
    double k_h, z_max, a, n, d_y, beta, gamma;
} Material;

struct Law {
    /* epp family: (k_lin, k_p, F_p) of the parameter set (laws.Law.element) */
    void (*element)(const double *r, const int *i, double *k_lin, double *k_p, double *f_p);
    /* smooth family: the material's constants (k_lin, k_h, z_max, a, n and the law's own) */
    void (*constants)(Material *mat, const double *r, const int *i);
    /* smooth family: Phi(z) of z' = v_b Phi for the direction of dx, and dPhi/dz into *dphi
     * unless dphi is NULL */
    double (*phi)(const Material *mat, double z, double dx, double *dphi);
    /* Newmark: the force at x_b, *tangent = dF/dx_b and *xp1 the trial x_p */
    double (*set_trial)(const Material *mat, double x_b, double x_b0, double x_p,
                        double *tangent, double *xp1);
    /* Newmark: the step from x_b0 (x_p) to x_b (xp1) with force f is committed: the energy
     * it dissipated into *energy, the slip state into *state */
    void (*commit)(const Material *mat, double x_b, double x_b0, double x_p, double xp1,
                   double f, double *energy, double *state);
};

/* The law of a parameter set with a valid bearing.model. */
const Law *law_of(const int *i);

/* Whether the parameters ask for a nonlinear bearing (a fixed base has none). */
int law_is_nonlinear(const double *r, const int *i);

/* The law's material on a validated parameter set. */
void law_material(Material *mat, const double *r, const int *i);

/* 0, or 1 and msg holds the first bearing parameter the law cannot run with: the checks of
 * law_table.h's LAW_CHECKS evaluated as laws.Check.failure does (laws.validate's words). */
int law_validate(const double *r, const int *i, char *msg, size_t size);

/* The stiffness the base carries at small amplitudes (laws.Law.initial_stiffness_of): the
 * element's k_lin + k_p, a rigid stick adding none; a smooth law's k_lin + k_h A. */
double law_initial_stiffness(const double *r, const int *i);

/* W = (m_e + m_s + m_b) g, the weight the bearings carry (laws.weight). */
double law_weight(const double *r);

#endif
