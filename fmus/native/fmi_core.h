/* The version-independent part of the FMI layers (fmi2.c, fmi3.c): one instance of a unit,
 * its variables, the state machine, logging, doStep and the FMU state.
 *
 * Compiled with the FMU's generated fmu_config.h (fmus/native/build.py), which names the
 * unit: VR_OWNER ("vehicle"), VR_UNIT_ID, the unit's vars struct, API and table:
 *   typedef <unit>_vars vr_unit_vars;  typedef <unit> vr_unit_t;
 *   VR_UNIT_NEW VR_UNIT_FREE VR_UNIT_SETUP VR_UNIT_STEP VR_UNIT_OUTPUTS VR_UNIT_STATE_SIZE
 *   VR_UNIT_STATE_SAVE VR_UNIT_STATE_LOAD VR_VARS_DEFAULTS VR_VAR_TABLE VR_N_VARS
 *   VR_VR_CODE_ORIGIN VR_VR_TIME VR_CONFIG_N VR_CODE_ORIGIN
 */
#ifndef VRCOSIM_FMI_CORE_H
#define VRCOSIM_FMI_CORE_H

#include <stddef.h>
#include "unit.h"
#include "fmi_state.h"
#include "fmu_config.h"

/* the build's instantiation token (the modelDescription's guid / instantiationToken): the
 * generated fmu_token.c, the one file that differs between two builds of one configuration,
 * so that a rebuild takes every other object from the object cache (fmus/objects.py) */
extern const char vr_token[];

/* the largest number of internal steps one doStep may take (a bounded cost per call) */
#ifndef VR_MAX_INTERNAL_STEPS
#define VR_MAX_INTERNAL_STEPS 10000000L
#endif

/* log categories (bits), as declared in the modelDescription */
enum { VR_CAT_WARNING = 1, VR_CAT_DISCARD = 2, VR_CAT_ERROR = 4, VR_CAT_FATAL = 8,
       VR_CAT_ALL = 16, VR_CAT_VRCOSIM = 32 };

/* the version layer's logger: status, category name, message (already prefixed) */
typedef void (*vr_emit_fn)(void *layer, int status, const char *category, const char *message);

typedef struct {
    char name[128];              /* instance name, the [prefix] of every message */
    int fmi;                     /* 2 or 3 */
    unsigned state;              /* one VR_ST_* bit */
    int logging_on;              /* debug logging */
    unsigned categories;         /* enabled categories (VR_CAT_* bits) */
    vr_emit_fn emit;
    void *layer;                 /* handed back to emit */
    vr_unit_vars vars;           /* parameters, inputs, outputs */
    vr_unit_t *unit;
    int unit_ready;              /* set up with the current parameters */
    int initialized;             /* exitInitializationMode succeeded */
    int outputs_valid;           /* vars' outputs are those of the state and inputs */
    double start_time, time;
    char last_error[VR_LOG_SIZE];
    int errors;                  /* error messages since the call began */
    vr_logger log;               /* what the unit logs through (core_unit_log) */
} vr_instance;

/* allocate and initialize an instance (NULL when out of memory) */
vr_instance *vr_core_new(const char *name, int fmi, int logging_on, vr_emit_fn emit, void *layer);
void vr_core_free(vr_instance *inst);

/* log a message of the layer with the [instance] prefix (errors always reach the host) */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
void vr_core_log(vr_instance *inst, int status, const char *fmt, ...);

/* VR_OK if `call` (VR_CALL_*) is allowed in the current state, else the message, VR_ERROR */
int vr_core_allowed(vr_instance *inst, int call);
/* the Error of a failed call: one message of category vrcosimError naming the call */
int vr_core_failed(vr_instance *inst, int call, int status);
/* the FMI function name of a call */
const char *vr_core_call_name(const vr_instance *inst, int call);

int vr_core_set_debug_logging(vr_instance *inst, int on, size_t n, const char *const *categories);
int vr_core_setup_experiment(vr_instance *inst, double start_time);
int vr_core_enter_init(vr_instance *inst);
int vr_core_exit_init(vr_instance *inst);
int vr_core_terminate(vr_instance *inst);
int vr_core_reset(vr_instance *inst);

/* get/set by value reference; values of Integer and Boolean as int */
int vr_core_get_real(vr_instance *inst, int call, const unsigned *vr, size_t n, double *values);
int vr_core_set_real(vr_instance *inst, int call, const unsigned *vr, size_t n,
                     const double *values);
int vr_core_get_int(vr_instance *inst, int call, int kind, const unsigned *vr, size_t n,
                    int *values);
int vr_core_set_int(vr_instance *inst, int call, int kind, const unsigned *vr, size_t n,
                    const int *values);
int vr_core_get_string(vr_instance *inst, int call, const unsigned *vr, size_t n,
                       const char **values);
int vr_core_set_string(vr_instance *inst, int call, const unsigned *vr, size_t n,
                       const char *const *values);

/* doStep: VR_OK, VR_DISCARD or VR_ERROR */
int vr_core_do_step(vr_instance *inst, double t, double h);

/* FMU state: an opaque blob (magic "VRCS", format version, unit, configuration, sizes,
 * the instance's variables and status, the unit's doubles, a checksum) */
typedef struct vr_state vr_state;
int vr_core_get_state(vr_instance *inst, vr_state **state);
int vr_core_set_state(vr_instance *inst, const vr_state *state);
int vr_core_free_state(vr_instance *inst, vr_state **state);
int vr_core_state_size(vr_instance *inst, const vr_state *state, size_t *size);
int vr_core_serialize(vr_instance *inst, const vr_state *state, unsigned char *out, size_t size);
int vr_core_deserialize(vr_instance *inst, const unsigned char *data, size_t size,
                        vr_state **state);

#endif
