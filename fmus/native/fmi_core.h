/* The version-independent part of the FMI layers (fmi2.c, fmi3.c): one instance of a unit,
 * its variables, the state machine, logging, doStep and the FMU state.
 *
 * Neither this file nor fmi_core.c, fmi2.c and fmi3.c names a unit or a size: the unit is
 * the descriptor vr_unit of the FMU's generated fmu_unit.c (fmus/native/build.py), which
 * wraps the unit's API (vehicle_unit.h, pavement_unit.h) and its generated variable table
 * (<Unit>_vars.h). So these files compile once for every unit and configuration, and a
 * build of another wheel or load count takes their objects from the cache.
 */
#ifndef VRCOSIM_FMI_CORE_H
#define VRCOSIM_FMI_CORE_H

#include <stddef.h>
#include <stdint.h>
#include "unit.h"
#include "fmi_state.h"

/* the unit behind the FMI layer (fmu_unit.c, generated for one unit and configuration) */
typedef struct {
    const char *owner;            /* "vehicle" or "pavement": messages without an instance */
    uint32_t unit_id;             /* 1 vehicle, 2 pavement (the FMU state's) */
    const char *code_origin;      /* the value of the String variable code_origin */
    size_t vars_size;             /* sizeof the unit's <unit>_vars */
    size_t dt_offset;             /* offsetof(<unit>_vars, dt) */
    const vr_var *table;          /* the value-reference table, n_vars entries */
    size_t n_vars;
    unsigned vr_code_origin;      /* value reference of code_origin */
    unsigned vr_time;             /* value reference of time (FMI 3.0's independent) */
    uint32_t configuration_n;     /* the wheel or load count */
    void (*defaults)(void *vars);
    void *(*create)(void);
    void (*destroy)(void *unit);
    int (*setup)(void *unit, const void *vars, double t0, const vr_logger *log);
    int (*step)(void *unit, const void *vars, double t, double h, long max_internal_steps,
                const vr_logger *log);
    int (*outputs)(void *unit, void *vars, const vr_logger *log);
    long (*state_size)(const void *unit);
    void (*state_save)(const void *unit, double *out);
    int (*state_load)(void *unit, const double *in, long n);
} vr_unit_api;

extern const vr_unit_api vr_unit;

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
    void *vars;                  /* the unit's <unit>_vars: parameters, inputs, outputs */
    void *unit;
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
