/*
 * model.h - interface between the FMI-independent physics of one model and
 * the shared FMU runtime (fmu_core.c).  Each model file (guided_spring.c,
 * spring_damper_wall.c) implements exactly the objects declared here.
 *
 * All model variables are 64-bit reals addressed by their value reference.
 * Value reference 0 is reserved for the independent variable (time); model
 * variables use 1 .. MODEL_NUM_VARS.  The variable table itself is generated
 * from the Python metadata (hybrid_systems/fmu_build.py) into
 * <model>_vars.h, so modelDescription.xml and the C code cannot disagree.
 *
 * Part of the hybrid_systems project.  C99, no dependencies besides libc.
 */
#ifndef HS_MODEL_H
#define HS_MODEL_H

#include <stddef.h>

#define HS_MAX_VARS 512  /* value references 0 .. HS_MAX_VARS-1 (the controller FMU has ~270) */
#define HS_MAX_STATES 32 /* states kept inside doStep (continuous or discrete) */

typedef enum {
    HS_KIND_FIXED_PARAMETER = 0,   /* causality=parameter, variability=fixed */
    HS_KIND_TUNABLE_PARAMETER = 1, /* causality=parameter, variability=tunable */
    HS_KIND_INPUT = 2,             /* causality=input */
    HS_KIND_OUTPUT = 3,            /* causality=output, initial=calculated */
    HS_KIND_LOCAL = 4              /* causality=local, initial=calculated */
} HsVarKind;

typedef struct {
    const char *name;
    HsVarKind kind;
    double start;    /* default value (parameters, inputs); ignored otherwise */
    double min;      /* smallest legal value (parameters only) */
    int min_is_open; /* 1: the value must be strictly greater than min */
} HsVarInfo;

/* Everything that makes up the FMU state: plain old data, no pointers, so
 * that an FMU state snapshot is a byte copy of this struct. */
typedef struct {
    double time;              /* current communication point */
    double v[HS_MAX_VARS];    /* variable values indexed by value reference */
    double x[HS_MAX_STATES];  /* continuous states */
} HsModelData;

/* ---- provided by the model file --------------------------------------- */

extern const char HS_MODEL_IDENTIFIER[];  /* e.g. "GuidedSpring" */
extern const char HS_MODEL_TOKEN[];       /* FMI 2 GUID / FMI 3 instantiationToken */
extern const size_t HS_MODEL_NUM_VARS;    /* highest value reference in use */
extern const HsVarInfo HS_MODEL_VARS[];   /* indexed by value reference; [0] = time */
#ifdef HS_TEST_HOOKS
/* Test builds only (-DHS_TEST_HOOKS; the shipped FMUs neither have nor declare
 * these): value references of the tunable parameters fail_at_time (doStep
 * returns Error once the step's end reaches it) and abort_at_time (doStep
 * calls abort() there); a negative value means never. */
extern const unsigned HS_MODEL_FAIL_AT_TIME_VR;
extern const unsigned HS_MODEL_ABORT_AT_TIME_VR;
#endif

/* Check the parameters as a set (called at exitInitializationMode and after a
 * tunable parameter changed).  Returns 0 if valid, otherwise writes a reason
 * into msg and returns non-zero. */
int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len);

/* Set the continuous states to their initial values and compute all outputs
 * from the current inputs (initialization mode / exitInitializationMode). */
void hs_model_initialize(HsModelData *d);

/* Advance the model from d->time by h > 0 with the inputs held as documented.
 * Must update all outputs to their values at the end of the step.  Returns 0
 * on success, otherwise writes a reason into msg and returns non-zero.  Does
 * not touch d->time (the runtime does). */
int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len);

#endif /* HS_MODEL_H */
