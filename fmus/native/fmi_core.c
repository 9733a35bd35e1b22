/* The version-independent part of the FMI layers: see fmi_core.h.
 *
 * Statuses as INTERFACE.md v3 says: OK; Discard for a step the unit discards (a tire off
 * the plate); Error for a bad parameter, input, time, state or call sequence (the message
 * names the call and the state, or the variable and the value); Fatal only when the
 * instance is broken (out of memory). A doStep or exitInitializationMode that fails puts
 * the instance into the Error state of the standard (getters, get/set FMU state, reset and
 * free remain); a call in a state the standard does not allow is refused and changes
 * nothing. Every message starts with "[instance] "; errors and the reasons of a discarded
 * step reach the host's logger whether or not debug logging is on, the others follow
 * fmi2SetDebugLogging / fmi3SetDebugLogging (loggingOn and the categories).
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi_core.h"

/* ------------------------------------------------------------ logging */
static const char *status_category(int status)
{
    switch (status) {
    case VR_WARNING: return "logStatusWarning";
    case VR_DISCARD: return "logStatusDiscard";
    case VR_ERROR: return "logStatusError";
    case VR_FATAL: return "logStatusFatal";
    default: return "logAll";
    }
}

static unsigned category_bit(const char *category)
{
    static const char *const names[6] = {"logStatusWarning", "logStatusDiscard",
                                         "logStatusError", "logStatusFatal", "logAll",
                                         "vrcosimError"};
    unsigned i;
    for (i = 0; i < 6; ++i)
        if (strcmp(category, names[i]) == 0) return 1u << i;
    return 0;
}

static void emit(vr_instance *inst, int status, const char *category, const char *text)
{
    char message[VR_LOG_SIZE + 160];
    unsigned bit = category_bit(category);
    int shown;
    if (status >= VR_ERROR) {
        snprintf(inst->last_error, sizeof inst->last_error, "%s", text);
        inst->errors++;
        shown = 1;                    /* errors always reach the host */
    } else if (status == VR_DISCARD) {
        shown = 1;                    /* and why a step was discarded (a tire off the plate) */
    } else {
        shown = inst->logging_on && ((inst->categories & VR_CAT_ALL)
                                     || (inst->categories & bit));
    }
    if (!shown || inst->emit == NULL) return;
    snprintf(message, sizeof message, "[%s] %s", inst->name, text);
    inst->emit(inst->layer, status, category, message);
}

static void log_category(vr_instance *inst, int status, const char *category, const char *fmt,
                         va_list args)
{
    char text[VR_LOG_SIZE];
    vsnprintf(text, sizeof text, fmt, args);
    emit(inst, status, category, text);
}

void vr_core_log(vr_instance *inst, int status, const char *fmt, ...)
{
    va_list args;
    va_start(args, fmt);
    log_category(inst, status, status_category(status), fmt, args);
    va_end(args);
}

static void unit_log(void *env, int status, const char *message)
{
    vr_instance *inst = (vr_instance *)env;
    emit(inst, status, status_category(status), message);
}

static const vr_logger silent = {NULL, NULL};

const char *vr_core_call_name(const vr_instance *inst, int call)
{
    return inst->fmi == 3 ? vr_calls[call].fmi3 : vr_calls[call].fmi2;
}

int vr_core_allowed(vr_instance *inst, int call)
{
    const unsigned allowed = inst->fmi == 3 ? vr_calls[call].allowed3 : vr_calls[call].allowed2;
    if (allowed & inst->state) return VR_OK;
    if (call == VR_CALL_UNSUPPORTED) return VR_ERROR;
    vr_core_log(inst, VR_ERROR, "%s is not allowed in state %s (FMI %d.0 state machine)",
                vr_core_call_name(inst, call), vr_state_name(inst->state, inst->fmi), inst->fmi);
    return VR_ERROR;
}

int vr_core_failed(vr_instance *inst, int call, int status)
{
    char reason[VR_LOG_SIZE];
    snprintf(reason, sizeof reason, "%s", inst->last_error);
    if (status >= VR_ERROR) {
        char text[VR_LOG_SIZE + 96];
        if (inst->errors > 1)
            snprintf(text, sizeof text, "%s FMU: %s failed (%d errors above, the last: %s)",
                     vr_unit.owner, vr_core_call_name(inst, call), inst->errors, reason);
        else
            snprintf(text, sizeof text, "%s FMU: %s failed: %s", vr_unit.owner,
                     vr_core_call_name(inst, call), reason[0] ? reason : "(no reason given)");
        text[VR_LOG_SIZE - 1] = '\0';
        emit(inst, status, "vrcosimError", text);
    }
    return status;
}

/* ------------------------------------------------------------ life cycle */
vr_instance *vr_core_new(const char *name, int fmi, int logging_on, vr_emit_fn fn, void *layer)
{
    vr_instance *inst = (vr_instance *)calloc(1, sizeof(vr_instance));
    if (inst == NULL) return NULL;
    inst->vars = calloc(1, vr_unit.vars_size);
    inst->unit = inst->vars != NULL ? vr_unit.create() : NULL;
    if (inst->unit == NULL) {
        free(inst->vars);
        free(inst);
        return NULL;
    }
    snprintf(inst->name, sizeof inst->name, "%s", name && name[0] ? name : vr_unit.owner);
    inst->fmi = fmi;
    inst->state = VR_ST_INSTANTIATED;
    inst->logging_on = logging_on ? 1 : 0;
    inst->categories = VR_CAT_ALL;
    inst->emit = fn;
    inst->layer = layer;
    inst->log.fn = unit_log;
    inst->log.env = inst;
    vr_unit.defaults(inst->vars);
    return inst;
}

void vr_core_free(vr_instance *inst)
{
    if (inst == NULL) return;
    vr_unit.destroy(inst->unit);
    free(inst->vars);
    free(inst);
}

int vr_core_set_debug_logging(vr_instance *inst, int on, size_t n, const char *const *categories)
{
    size_t i;
    unsigned bits = 0;
    if (vr_core_allowed(inst, VR_CALL_SET_DEBUG_LOGGING) != VR_OK) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        unsigned bit = categories && categories[i] ? category_bit(categories[i]) : 0;
        if (bit == 0) {
            vr_core_log(inst, VR_ERROR, "%s: unknown log category '%s' (logStatusWarning, "
                        "logStatusDiscard, logStatusError, logStatusFatal, logAll, "
                        "vrcosimError)", vr_core_call_name(inst, VR_CALL_SET_DEBUG_LOGGING),
                        categories && categories[i] ? categories[i] : "(null)");
            return VR_ERROR;
        }
        bits |= bit;
    }
    inst->logging_on = on ? 1 : 0;
    inst->categories = n ? bits : VR_CAT_ALL;
    return VR_OK;
}

int vr_core_setup_experiment(vr_instance *inst, double start_time)
{
    if (vr_core_allowed(inst, inst->fmi == 3 ? VR_CALL_ENTER_INIT : VR_CALL_SETUP_EXPERIMENT)
        != VR_OK)
        return VR_ERROR;
    if (!vr_finite(start_time)) {
        char value[VR_REPR_SIZE];
        vr_core_log(inst, VR_ERROR, "the start time %s s is not finite",
                    vr_repr(start_time, value, sizeof value));
        return VR_ERROR;
    }
    inst->start_time = start_time;
    inst->time = start_time;
    inst->unit_ready = 0;
    inst->outputs_valid = 0;
    return VR_OK;
}

int vr_core_enter_init(vr_instance *inst)
{
    if (vr_core_allowed(inst, VR_CALL_ENTER_INIT) != VR_OK) return VR_ERROR;
    inst->state = VR_ST_INIT;
    return VR_OK;
}

int vr_core_exit_init(vr_instance *inst)
{
    int status;
    if (vr_core_allowed(inst, VR_CALL_EXIT_INIT) != VR_OK) return VR_ERROR;
    inst->last_error[0] = '\0';
    inst->errors = 0;
    status = vr_unit.setup(inst->unit, inst->vars, inst->start_time, &inst->log);
    inst->outputs_valid = 0;
    if (status != VR_OK) {
        inst->unit_ready = 0;
        inst->state = VR_ST_ERROR;
        return vr_core_failed(inst, VR_CALL_EXIT_INIT, status >= VR_ERROR ? status : VR_ERROR);
    }
    inst->unit_ready = 1;
    inst->initialized = 1;
    inst->time = inst->start_time;
    inst->state = VR_ST_STEP;
    return VR_OK;
}

int vr_core_terminate(vr_instance *inst)
{
    if (vr_core_allowed(inst, VR_CALL_TERMINATE) != VR_OK) return VR_ERROR;
    inst->state = VR_ST_TERMINATED;
    return VR_OK;
}

int vr_core_reset(vr_instance *inst)
{
    if (vr_core_allowed(inst, VR_CALL_RESET) != VR_OK) return VR_ERROR;
    vr_unit.defaults(inst->vars);
    inst->state = VR_ST_INSTANTIATED;
    inst->unit_ready = inst->initialized = inst->outputs_valid = 0;
    inst->start_time = inst->time = 0.0;
    inst->last_error[0] = '\0';
    return VR_OK;
}

/* ------------------------------------------------------------ variables */
static const char *kind_name(int kind)
{
    static const char *const names[4] = {"Real", "Integer", "Boolean", "String"};
    return kind >= 0 && kind < 4 ? names[kind] : "?";
}

/* the table entry of vr with the given kind, or NULL after the message */
static const vr_var *lookup(vr_instance *inst, int call, unsigned vr, int kind)
{
    const vr_var *var;
    if (vr >= vr_unit.n_vars || vr_unit.table[vr].vr != vr) {
        vr_core_log(inst, VR_ERROR, "%s: unknown value reference %u", vr_core_call_name(inst, call),
                    vr);
        return NULL;
    }
    var = &vr_unit.table[vr];
    if (var->kind != kind) {
        vr_core_log(inst, VR_ERROR, "%s: value reference %u (%s) is a%s %s variable",
                    vr_core_call_name(inst, call), vr, var->name,
                    var->kind == VR_INTEGER ? "n" : "", kind_name(var->kind));
        return NULL;
    }
    return var;
}

static void *field(vr_instance *inst, const vr_var *var)
{
    return (char *)inst->vars + var->offset;
}

/* the outputs of the current state and inputs into vars (once per change) */
static int compute_outputs(vr_instance *inst, int call)
{
    int status;
    if (inst->outputs_valid) return VR_OK;
    inst->errors = 0;
    if (!inst->unit_ready) {
        /* Initialization Mode: a provisional set-up with the parameters as they are */
        if (vr_unit.setup(inst->unit, inst->vars, inst->start_time, &silent) != VR_OK) {
            vr_core_log(inst, VR_ERROR, "%s: the outputs are not available: the %s "
                        "parameters are invalid (exitInitializationMode names them)",
                        vr_core_call_name(inst, call), vr_unit.owner);
            return VR_ERROR;
        }
        inst->unit_ready = 1;
    }
    status = vr_unit.outputs(inst->unit, inst->vars, &inst->log);
    if (status != VR_OK) {
        if (inst->initialized) inst->state = VR_ST_ERROR;
        return vr_core_failed(inst, call, VR_ERROR);
    }
    inst->outputs_valid = 1;
    return VR_OK;
}

int vr_core_get_real(vr_instance *inst, int call, const unsigned *vr, size_t n, double *values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        const vr_var *var;
        if (inst->fmi == 3 && vr[i] == vr_unit.vr_time) {
            values[i] = inst->time;
            continue;
        }
        var = lookup(inst, call, vr[i], VR_REAL);
        if (var == NULL) return VR_ERROR;
        if (var->causality == VR_OUTPUT && compute_outputs(inst, call) != VR_OK)
            return VR_ERROR;
        values[i] = *(const double *)field(inst, var);
    }
    return VR_OK;
}

/* 1 (after the message) if var cannot be set now; value_text formats the value only then */
typedef struct { int kind; double real; int integer; const char *string; } vr_value;

static const char *value_text(const vr_value *value, char *buf, size_t n)
{
    if (value->kind == VR_REAL) return vr_repr(value->real, buf, n);
    if (value->kind == VR_BOOLEAN) snprintf(buf, n, "%s", value->integer ? "true" : "false");
    else if (value->kind == VR_INTEGER) snprintf(buf, n, "%d", value->integer);
    else snprintf(buf, n, "'%s'", value->string ? value->string : "");
    return buf;
}

static int refuse_fixed(vr_instance *inst, int call, const vr_var *var, const vr_value *v)
{
    char value[VR_STRING_SIZE + 8];
    if (var->causality != VR_OUTPUT && !(var->causality == VR_PARAMETER && inst->initialized))
        return 0;
    value_text(v, value, sizeof value);
    if (var->causality == VR_OUTPUT) {
        vr_core_log(inst, VR_ERROR, "%s: %s is an output; refusing to set it to %s",
                    vr_core_call_name(inst, call), var->name, value);
        return 1;
    }
    if (var->causality == VR_PARAMETER && inst->initialized) {
        vr_core_log(inst, VR_ERROR, "%s: parameter %s is fixed after initialization; refusing "
                    "to set it to %s", vr_core_call_name(inst, call), var->name, value);
        return 1;
    }
    return 0;
}

static void changed(vr_instance *inst, const vr_var *var)
{
    inst->outputs_valid = 0;
    if (var->causality == VR_PARAMETER) inst->unit_ready = 0;
}

int vr_core_set_real(vr_instance *inst, int call, const unsigned *vr, size_t n,
                     const double *values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        vr_value value = {0, 0.0, 0, NULL};
        const vr_var *var;
        if (inst->fmi == 3 && vr[i] == vr_unit.vr_time) {
            vr_core_log(inst, VR_ERROR, "%s: time (value reference %u) is the independent "
                        "variable; it cannot be set", vr_core_call_name(inst, call), vr[i]);
            return VR_ERROR;
        }
        var = lookup(inst, call, vr[i], VR_REAL);
        if (var == NULL) return VR_ERROR;
        value.kind = VR_REAL;
        value.real = values[i];
        if (refuse_fixed(inst, call, var, &value)) return VR_ERROR;
        *(double *)field(inst, var) = values[i];
        changed(inst, var);
    }
    return VR_OK;
}

int vr_core_get_int(vr_instance *inst, int call, int kind, const unsigned *vr, size_t n,
                    int *values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        const vr_var *var = lookup(inst, call, vr[i], kind);
        if (var == NULL) return VR_ERROR;
        values[i] = *(const int *)field(inst, var);
    }
    return VR_OK;
}

int vr_core_set_int(vr_instance *inst, int call, int kind, const unsigned *vr, size_t n,
                    const int *values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        vr_value value = {0, 0.0, 0, NULL};
        const vr_var *var = lookup(inst, call, vr[i], kind);
        if (var == NULL) return VR_ERROR;
        value.kind = kind;
        value.integer = values[i];
        if (refuse_fixed(inst, call, var, &value)) return VR_ERROR;
        *(int *)field(inst, var) = kind == VR_BOOLEAN ? (values[i] ? 1 : 0) : values[i];
        changed(inst, var);
    }
    return VR_OK;
}

int vr_core_get_string(vr_instance *inst, int call, const unsigned *vr, size_t n,
                       const char **values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        const vr_var *var;
        if (vr[i] == vr_unit.vr_code_origin) {
            values[i] = vr_unit.code_origin;
            continue;
        }
        var = lookup(inst, call, vr[i], VR_STRING);
        if (var == NULL) return VR_ERROR;
        values[i] = (const char *)field(inst, var);
    }
    return VR_OK;
}

int vr_core_set_string(vr_instance *inst, int call, const unsigned *vr, size_t n,
                       const char *const *values)
{
    size_t i;
    if (vr_core_allowed(inst, call) != VR_OK) return VR_ERROR;
    if (n && (vr == NULL || values == NULL)) return VR_ERROR;
    for (i = 0; i < n; ++i) {
        vr_value value = {0, 0.0, 0, NULL};
        const vr_var *var;
        if (vr[i] == vr_unit.vr_code_origin) {
            vr_core_log(inst, VR_ERROR, "%s: code_origin is calculated; it cannot be set",
                        vr_core_call_name(inst, call));
            return VR_ERROR;
        }
        var = lookup(inst, call, vr[i], VR_STRING);
        if (var == NULL) return VR_ERROR;
        if (values[i] == NULL || strlen(values[i]) >= VR_STRING_SIZE) {
            vr_core_log(inst, VR_ERROR, "%s: the value of %s must be a string of at most %d "
                        "bytes", vr_core_call_name(inst, call), var->name, VR_STRING_SIZE - 1);
            return VR_ERROR;
        }
        value.kind = VR_STRING;
        value.string = values[i];
        if (refuse_fixed(inst, call, var, &value)) return VR_ERROR;
        vr_copy_string((char *)field(inst, var), values[i]);
        changed(inst, var);
    }
    return VR_OK;
}

/* ------------------------------------------------------------ doStep */
/* the unit's internal step dt (s), a parameter of its vars */
static double unit_dt(const vr_instance *inst)
{
    double dt;
    memcpy(&dt, (const char *)inst->vars + vr_unit.dt_offset, sizeof dt);
    return dt;
}

int vr_core_do_step(vr_instance *inst, double t, double h)
{
    char rt[VR_REPR_SIZE], rh[VR_REPR_SIZE];
    double tolerance;
    int status;
    if (vr_core_allowed(inst, VR_CALL_DO_STEP) != VR_OK) return VR_ERROR;
    inst->last_error[0] = '\0';
    inst->errors = 0;
    if (!vr_finite(t) || !vr_finite(h)) {
        vr_core_log(inst, VR_ERROR, "doStep: communication point %s s and step %s s must be "
                    "finite", vr_repr(t, rt, sizeof rt), vr_repr(h, rh, sizeof rh));
        inst->state = VR_ST_ERROR;
        return vr_core_failed(inst, VR_CALL_DO_STEP, VR_ERROR);
    }
    tolerance = 1e-6 * unit_dt(inst) + 1e-12 * (inst->time < 0 ? -inst->time : inst->time);
    if ((t - inst->time > tolerance) || (inst->time - t > tolerance)) {
        char rtime[VR_REPR_SIZE];
        vr_core_log(inst, VR_ERROR, "doStep: communication point %s s does not match the %s "
                    "FMU's time %s s", vr_repr(t, rt, sizeof rt), vr_unit.owner,
                    vr_repr(inst->time, rtime, sizeof rtime));
        inst->state = VR_ST_ERROR;
        return vr_core_failed(inst, VR_CALL_DO_STEP, VR_ERROR);
    }
    inst->outputs_valid = 0;
    status = vr_unit.step(inst->unit, inst->vars, t, h, VR_MAX_INTERNAL_STEPS, &inst->log);
    if (status == VR_OK) {
        inst->time = t + h;
        return VR_OK;
    }
    if (status == VR_DISCARD) {
        inst->state = VR_ST_STEP_FAILED;
        return VR_DISCARD;
    }
    inst->state = VR_ST_ERROR;
    return vr_core_failed(inst, VR_CALL_DO_STEP, status >= VR_ERROR ? status : VR_ERROR);
}

/* ------------------------------------------------------------ FMU state */
#define VR_STATE_MAGIC "VRCS"
#define VR_STATE_FORMAT 3u   /* 2: the pavement's X_creep; 3: the vars after the header */

/* the header of a state; after it, in one block: the unit's vars (vars_size bytes, padded
 * to 8), the checksum (FNV-1a 64 of every byte before it and of the doubles), the unit's
 * doubles (n_doubles, at least one allocated) */
struct vr_state {
    char magic[4];
    uint32_t format;            /* VR_STATE_FORMAT */
    uint32_t unit_id;           /* vr_unit.unit_id: 1 vehicle, 2 pavement */
    uint32_t token_hash;        /* FNV-1a of the instantiation token: this build */
    uint32_t configuration;     /* vr_unit.n_vars, vr_unit.configuration_n */
    uint32_t vars_size;         /* vr_unit.vars_size */
    uint32_t n_doubles;         /* the unit's state */
    uint32_t fsm;               /* the state machine's state */
    uint32_t flags;             /* 1: initialized, 2: unit set up */
    uint32_t reserved;
    double start_time, time;
};

static uint32_t fnv32(const char *text)
{
    uint32_t h = 2166136261u;
    for (; *text; ++text) {
        h ^= (unsigned char)*text;
        h *= 16777619u;
    }
    return h;
}

static uint64_t fnv64(const unsigned char *data, size_t n, uint64_t h)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        h ^= data[i];
        h *= UINT64_C(1099511628211);
    }
    return h;
}

/* byte offsets in a state of this unit: its checksum, its doubles (after the padded vars) */
static size_t checksum_offset(void)
{
    return sizeof(vr_state) + ((vr_unit.vars_size + 7u) & ~(size_t)7u);
}

static size_t doubles_offset(void)
{
    return checksum_offset() + sizeof(uint64_t);
}

static size_t state_bytes(uint32_t n_doubles)
{
    return doubles_offset() + (n_doubles ? n_doubles : 1) * sizeof(double);
}

static void *state_vars(const vr_state *s)
{
    return (unsigned char *)s + sizeof(vr_state);
}

static double *state_doubles(const vr_state *s)
{
    return (double *)((unsigned char *)s + doubles_offset());
}

static uint64_t state_checksum(const vr_state *s)
{
    uint64_t h = fnv64((const unsigned char *)s, checksum_offset(),
                       UINT64_C(14695981039346656037));
    return fnv64((const unsigned char *)state_doubles(s), s->n_doubles * sizeof(double), h);
}

static uint64_t stored_checksum(const vr_state *s)
{
    uint64_t checksum;
    memcpy(&checksum, (const unsigned char *)s + checksum_offset(), sizeof checksum);
    return checksum;
}

static uint32_t configuration(void)
{
    return ((uint32_t)vr_unit.n_vars << 16) ^ vr_unit.configuration_n;
}

int vr_core_get_state(vr_instance *inst, vr_state **state)
{
    long n;
    vr_state *s;
    uint64_t checksum;
    if (vr_core_allowed(inst, VR_CALL_GET_STATE) != VR_OK) return VR_ERROR;
    if (state == NULL) return VR_ERROR;
    n = inst->unit_ready ? vr_unit.state_size(inst->unit) : 0;
    if (n < 0 || n > 100000000L) return VR_ERROR;
    s = *state;
    if (s != NULL && s->n_doubles != (uint32_t)n) {     /* reuse only a state of the same size */
        free(s);
        s = NULL;
    }
    if (s == NULL) s = (vr_state *)calloc(1, state_bytes((uint32_t)n));
    if (s == NULL) {
        vr_core_log(inst, VR_FATAL, "%s: out of memory", vr_core_call_name(inst, VR_CALL_GET_STATE));
        *state = NULL;
        return VR_FATAL;
    }
    memcpy(s->magic, VR_STATE_MAGIC, 4);
    s->format = VR_STATE_FORMAT;
    s->unit_id = vr_unit.unit_id;
    s->token_hash = fnv32(vr_token);
    s->configuration = configuration();
    s->vars_size = (uint32_t)vr_unit.vars_size;
    s->n_doubles = (uint32_t)n;
    s->fsm = inst->state;
    s->flags = (inst->initialized ? 1u : 0u) | (inst->unit_ready ? 2u : 0u);
    s->reserved = 0;
    s->start_time = inst->start_time;
    s->time = inst->time;
    memcpy(state_vars(s), inst->vars, vr_unit.vars_size);
    if (n) vr_unit.state_save(inst->unit, state_doubles(s));
    checksum = state_checksum(s);
    memcpy((unsigned char *)s + checksum_offset(), &checksum, sizeof checksum);
    *state = s;
    return VR_OK;
}

/* a state of this build and configuration, undamaged: VR_OK, else the message */
static int state_valid(vr_instance *inst, int call, const vr_state *s, size_t size)
{
    const char *why = NULL;
    if (s == NULL) why = "no state (NULL)";
    else if (size < sizeof(vr_state)) why = "too short to be one";
    else if (memcmp(s->magic, VR_STATE_MAGIC, 4) != 0) why = "not a vrcosim state (no magic VRCS)";
    else if (s->format != VR_STATE_FORMAT) why = "of another format version";
    else if (s->unit_id != vr_unit.unit_id) why = "of another unit";
    else if (s->token_hash != fnv32(vr_token)) why = "of another build of this FMU";
    else if (s->configuration != configuration() || s->vars_size != vr_unit.vars_size)
        why = "of another configuration (number of wheels or loads)";
    else if (s->n_doubles > 100000000u || size != state_bytes(s->n_doubles))
        why = "of the wrong size";
    else if (stored_checksum(s) != state_checksum(s)) why = "damaged (checksum)";
    else if (!(s->fsm == VR_ST_INSTANTIATED || s->fsm == VR_ST_INIT || s->fsm == VR_ST_STEP
               || s->fsm == VR_ST_STEP_FAILED || s->fsm == VR_ST_TERMINATED
               || s->fsm == VR_ST_ERROR))
        why = "damaged (state machine)";
    if (why == NULL) return VR_OK;
    vr_core_log(inst, VR_ERROR, "%s: the state is %s; the instance is left as it was",
                vr_core_call_name(inst, call), why);
    return VR_ERROR;
}

static int parameters_equal(const void *a, const void *b)
{
    size_t i;
    for (i = 0; i < vr_unit.n_vars; ++i) {
        const vr_var *var = &vr_unit.table[i];
        const char *pa = (const char *)a + var->offset, *pb = (const char *)b + var->offset;
        size_t size = var->kind == VR_REAL ? sizeof(double)
                      : var->kind == VR_STRING ? VR_STRING_SIZE : sizeof(int);
        if (var->causality != VR_PARAMETER) continue;
        if (var->kind == VR_STRING ? strcmp(pa, pb) != 0 : memcmp(pa, pb, size) != 0) return 0;
    }
    return 1;
}

static int apply_state(vr_instance *inst, const vr_state *s)
{
    const void *vars = state_vars(s);
    if (s->flags & 2u) {
        if (!(inst->unit_ready && parameters_equal(inst->vars, vars))) {
            inst->unit_ready = 0;
            if (vr_unit.setup(inst->unit, vars, s->start_time, &inst->log) != VR_OK)
                return VR_ERROR;
        }
        if (vr_unit.state_load(inst->unit, state_doubles(s), (long)s->n_doubles) != VR_OK)
            return VR_ERROR;
        inst->unit_ready = 1;
    } else {
        inst->unit_ready = 0;
    }
    memcpy(inst->vars, vars, vr_unit.vars_size);
    inst->state = s->fsm;
    inst->initialized = (s->flags & 1u) ? 1 : 0;
    inst->start_time = s->start_time;
    inst->time = s->time;
    inst->outputs_valid = 0;
    return VR_OK;
}

int vr_core_set_state(vr_instance *inst, const vr_state *state)
{
    vr_state *backup = NULL;
    int status;
    if (vr_core_allowed(inst, VR_CALL_SET_STATE) != VR_OK) return VR_ERROR;
    if (state_valid(inst, VR_CALL_SET_STATE, state,
                    state ? state_bytes(state->n_doubles) : 0) != VR_OK)
        return VR_ERROR;
    status = vr_core_get_state(inst, &backup);
    if (status != VR_OK) return status;
    if (apply_state(inst, state) != VR_OK) {
        apply_state(inst, backup);
        free(backup);
        vr_core_log(inst, VR_ERROR, "%s: the state could not be restored (its parameters or "
                    "sizes do not fit this unit); the instance is left as it was",
                    vr_core_call_name(inst, VR_CALL_SET_STATE));
        return VR_ERROR;
    }
    free(backup);
    return VR_OK;
}

int vr_core_free_state(vr_instance *inst, vr_state **state)
{
    if (vr_core_allowed(inst, VR_CALL_FREE_STATE) != VR_OK) return VR_ERROR;
    if (state == NULL) return VR_OK;
    free(*state);
    *state = NULL;
    return VR_OK;
}

int vr_core_state_size(vr_instance *inst, const vr_state *state, size_t *size)
{
    if (vr_core_allowed(inst, VR_CALL_STATE_SIZE) != VR_OK) return VR_ERROR;
    if (size == NULL || state == NULL) return VR_ERROR;
    if (memcmp(state->magic, VR_STATE_MAGIC, 4) != 0) {
        vr_core_log(inst, VR_ERROR, "%s: not a state of this FMU",
                    vr_core_call_name(inst, VR_CALL_STATE_SIZE));
        return VR_ERROR;
    }
    *size = state_bytes(state->n_doubles);
    return VR_OK;
}

int vr_core_serialize(vr_instance *inst, const vr_state *state, unsigned char *out, size_t size)
{
    if (vr_core_allowed(inst, VR_CALL_SERIALIZE) != VR_OK) return VR_ERROR;
    if (state == NULL || out == NULL || memcmp(state->magic, VR_STATE_MAGIC, 4) != 0) {
        vr_core_log(inst, VR_ERROR, "%s: not a state of this FMU",
                    vr_core_call_name(inst, VR_CALL_SERIALIZE));
        return VR_ERROR;
    }
    if (size != state_bytes(state->n_doubles)) {
        vr_core_log(inst, VR_ERROR, "%s: size %lu, the state has %lu bytes",
                    vr_core_call_name(inst, VR_CALL_SERIALIZE), (unsigned long)size,
                    (unsigned long)state_bytes(state->n_doubles));
        return VR_ERROR;
    }
    memcpy(out, state, size);
    return VR_OK;
}

int vr_core_deserialize(vr_instance *inst, const unsigned char *data, size_t size,
                        vr_state **state)
{
    vr_state *s;
    if (vr_core_allowed(inst, VR_CALL_DESERIALIZE) != VR_OK) return VR_ERROR;
    if (state == NULL) return VR_ERROR;
    if (data == NULL || size < sizeof(vr_state) || size > state_bytes(100000000u)) {
        vr_core_log(inst, VR_ERROR, "%s: %lu bytes are not a state of this FMU",
                    vr_core_call_name(inst, VR_CALL_DESERIALIZE), (unsigned long)size);
        return VR_ERROR;
    }
    s = (vr_state *)calloc(1, size > sizeof(vr_state) ? size : sizeof(vr_state));
    if (s == NULL) {
        vr_core_log(inst, VR_FATAL, "%s: out of memory", vr_core_call_name(inst, VR_CALL_DESERIALIZE));
        return VR_FATAL;
    }
    memcpy(s, data, size);
    if (state_valid(inst, VR_CALL_DESERIALIZE, s, size) != VR_OK) {
        free(s);
        return VR_ERROR;
    }
    *state = s;
    return VR_OK;
}
