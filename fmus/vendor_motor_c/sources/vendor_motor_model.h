/*
 * VendorMotor: brushed DC gearmotor with armature inductance, current and voltage limits,
 * viscous + smoothed Coulomb friction and a lossy gearbox. Speed in, torque out.
 *
 * Plain C99, no FMI dependency: vendor_motor_fmi2.c wraps it as an FMI 2.0 Co-Simulation FMU.
 * All quantities SI. See docs/fmus/vendor_motor_c.md for equations and assumptions.
 */
#ifndef VENDOR_MOTOR_MODEL_H
#define VENDOR_MOTOR_MODEL_H

#include <stddef.h>

/* Parameters (value references 8..20, in this order; see modelDescription.xml). */
typedef struct {
    double R_a;     /* [Ohm]       armature resistance                                   */
    double L_a;     /* [H]         armature inductance, >= 0 (0: algebraic current)      */
    double k_t;     /* [N.m/A]     torque constant                                       */
    double k_e;     /* [V.s/rad]   back-EMF constant                                     */
    double J_m;     /* [kg.m2]     rotor inertia (reported reflected as J_out only)      */
    double b_v;     /* [N.m.s/rad] viscous friction at the motor shaft                   */
    double T_c;     /* [N.m]       Coulomb friction at the motor shaft                   */
    double w_eps;   /* [rad/s]     speed scale of the tanh friction / efficiency blend   */
    double eta;     /* [1]         gearbox efficiency, 0 < eta <= 1                      */
    double n_gear;  /* [1]         gear ratio, motor speed / output speed                */
    double i_max;   /* [A]         drive current limit                                   */
    double u_max;   /* [V]         drive terminal-voltage limit                          */
    double i_a0;    /* [A]         armature current at the start                         */
} vm_params;

/* Inputs (value references 0..2). */
typedef struct {
    double u_cmd;   /* [V]     commanded terminal voltage          */
    double w_out;   /* [rad/s] output-shaft speed                  */
    double phi_out; /* [rad]   output-shaft angle (not used here)  */
} vm_inputs;

/* Outputs (value references 3..7). */
typedef struct {
    double T_out;   /* [N.m]   torque on the output shaft                  */
    double i_a;     /* [A]     armature current                            */
    double w_m;     /* [rad/s] motor speed n_gear * w_out                  */
    double T_m;     /* [N.m]   electromagnetic motor torque k_t * i_a       */
    double u_term;  /* [V]     terminal voltage applied by the drive        */
} vm_outputs;

/* Step result flags. */
#define VM_LIMITER_ACTIVE   1  /* the current limiter held |i_a| at i_max at the end of the step  */
#define VM_LIMITER_EXCEEDED 2  /* back-driven beyond the drive's authority: |i_a| > i_max          */

/* Vendor default parameters (FAULHABER 3890 CR 18 V class; see the documentation). */
void vm_default_params(vm_params *p);

/* Check every parameter; returns the number of invalid ones and writes a message naming each
 * (name = value, rule) into msg (always NUL-terminated when n > 0). */
int vm_check_params(const vm_params *p, char *msg, size_t n);

/* Reflected rotor inertia at the output shaft, J_m n_gear^2 [kg.m2]. */
double vm_reflected_inertia(const vm_params *p);

/* Outputs for armature current i_a and the present inputs (no time advance). */
void vm_outputs_at(const vm_params *p, const vm_inputs *in, double i_a, vm_outputs *out);

/* Advance the armature current over a step h >= 0 with the inputs held; returns the new current
 * and sets *flags (VM_* bits). Exact for the held inputs (exponential solution). With L_a = 0 it
 * is the algebraic current of the inputs (limits applied), independent of i_a and h. */
double vm_step_current(const vm_params *p, const vm_inputs *in, double i_a, double h, int *flags);

#endif
