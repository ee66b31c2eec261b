/* The per-model interface of the standalone FMI 2.0 co-simulation layer (fmu_layer.c).
 *
 * One FMU binary = the generic layer + one model. The model's C file includes its
 * generated config header (<identifier>_config.h, written by
 * crane_standalone.config_header from the FMU's crane_fmi.tables VariableTable: value
 * references as VR_<NAME> macros, FMU_GUID, FMU_STATE_IDENTITY, FMU_VARIABLE_TABLE) and
 * defines the one descriptor the layer links against:
 *
 *     static const FmuVariable variables[FMU_N_VARIABLES] = {FMU_VARIABLE_TABLE};
 *     const FmuModel fmu_model = {FMU_MODEL_IDENTIFIER, FMU_GUID, FMU_STATE_IDENTITY,
 *                                 FMU_N_VARIABLES, variables, sizeof(MyModel), ...hooks};
 *
 * What the layer does, so that a model does not (the pythonfmu flavour's
 * crane_fmi/slave_base.py, with the standard's statuses): every argument check, the
 * life cycle, value references and types, fixed parameters after initialization,
 * inputs saturated to their range (warned once), parameters checked against their
 * range before `initialize`, steps that must follow each other, non-finite outputs
 * after a step refused, FMU states (a parsed, checksummed record), logging with '%'
 * escaped. A model sees only its own block, the values array and the context below.
 *
 * Values: ctx->values[vr] for every variable, by value reference, all types as doubles
 * (Integers as whole numbers, Booleans 0.0/1.0), as the Python slave's self.values.
 * Inputs and parameters are written only by the layer (set calls, states); a hook
 * writes outputs (and, if it must, inputs, as TruckCrane's start hoist force).
 *
 * Hooks return FMU_OK, or FMU_DISCARD / FMU_ERROR after fmu_why() said why; the layer
 * composes and logs the message (with the prefix the Python slave uses, e.g.
 * "initialization failed: " + why) and puts the instance in its error state (the
 * Python slave's `failed`): steps are then refused until fmi2Reset or fmi2SetFMUstate.
 * A `why` is written as the Python flavour's exception text: "ValueError: ...".
 *
 * Thread safety: the layer keeps no mutable globals; a model must not either (one
 * instance is used by one thread at a time; different instances run concurrently).
 */
#ifndef CRANE_FMU_MODEL_H
#define CRANE_FMU_MODEL_H

#include <stddef.h>

typedef enum { FMU_REAL = 0, FMU_INTEGER = 1, FMU_BOOLEAN = 2 } FmuType;
typedef enum { FMU_PARAMETER = 0, FMU_INPUT = 1, FMU_OUTPUT = 2 } FmuCausality;
typedef enum { FMU_FIXED = 0, FMU_TUNABLE = 1, FMU_DISCRETE = 2, FMU_CONTINUOUS = 3 } FmuVariability;

/* One row of the variable table (generated; the value reference is the row index). */
typedef struct {
    const char *name;
    FmuType type;
    FmuCausality causality;
    FmuVariability variability;
    double start;
    double min, max;                /* -HUGE_VAL / HUGE_VAL where the table has no bound */
    const char *min_text, *max_text; /* the bounds as Python's str() writes them ("None"), for messages */
} FmuVariable;

/* What a hook answers. */
typedef enum { FMU_OK = 0, FMU_DISCARD = 1, FMU_ERROR = 2 } FmuResult;

/* Message levels for fmu_log (the fmi2Status values). */
typedef enum { FMU_LOG_OK = 0, FMU_LOG_WARNING = 1, FMU_LOG_DISCARD = 2, FMU_LOG_ERROR = 3 } FmuLogLevel;

/* What a hook gets besides its own block: valid for the duration of the call only. */
typedef struct FmuContext {
    double *values;                 /* by value reference (see above) */
    double time;                    /* communication time: the start time in initialization */
    const char *instance_name;      /* as the host gave it (any bytes) */
    void *layer;                    /* the layer's: do not touch */
} FmuContext;

/* Bytes for fmu_repr / fmu_g results. */
#define FMU_NUMBER_TEXT 40

typedef struct FmuModel {
    const char *identifier;         /* modelIdentifier = modelName */
    const char *guid;               /* fmi2Instantiate refuses any other */
    unsigned char state_identity[16]; /* first 16 bytes of SHA-256(guid): serialized states carry it */
    size_t n_variables;
    const FmuVariable *variables;

    /* instance size: bytes of the model's own block. The layer allocates it zeroed and
     * never moves it; it may hold two blocks at once (fmi2SetFMUstate builds the
     * state's model in a second block and keeps whichever succeeds). */
    size_t instance_size;

    /* create (optional): a zeroed block becomes a model that is not yet initialized
     * (allocate workspace here). Called at fmi2Instantiate and fmi2Reset, and before
     * `initialize` on a block that an earlier `initialize` saw: `initialize` always
     * gets a block fresh from `create`. FMU_ERROR fails fmi2Instantiate (message
     * "fmi2Instantiate: " + why) or the call that needed the block. */
    FmuResult (*create)(void *model, FmuContext *ctx);

    /* free (optional): release what create/initialize allocated; the layer frees the
     * block itself. Called for every block create was called on, also after a failed
     * create or initialize. */
    void (*free)(void *model);

    /* enter initialization (optional): fmi2EnterInitializationMode accepted. */
    FmuResult (*enter_initialization)(void *model, FmuContext *ctx);

    /* check parameters (optional): at fmi2ExitInitializationMode, before the layer's
     * own range check; why is logged as it is (TruckCrane: the physics package's
     * parameter messages, which know ranges that depend on other parameters). */
    FmuResult (*check_parameters)(void *model, FmuContext *ctx);

    /* exit initialization: build the model from the parameters in ctx->values (all
     * finite and within range) on a freshly created block and write the initial
     * outputs. FMU_ERROR -> fmi2Error, logged "initialization failed: " + why. */
    FmuResult (*initialize)(void *model, FmuContext *ctx);

    /* outputs in initialization mode (optional): called before each get call between
     * fmi2EnterInitializationMode and fmi2ExitInitializationMode (no model built yet;
     * TruckCrane reports its drive coordinates' start parameters as outputs there).
     * FMU_ERROR -> logged "start outputs failed: " + why, the get call answers fmi2Error. */
    FmuResult (*outputs_in_initialization)(void *model, FmuContext *ctx);

    /* do_step: advance from t to t + h (the layer checked that t is where the last
     * step ended and h > 0 finite), reading inputs and writing outputs in ctx->values.
     * FMU_DISCARD: the step is refused (fmi2Discard, fmi2Terminated true), logged
     * "step at t=T (h=H) failed: " + why; FMU_ERROR the same with fmi2Error. A refused
     * step leaves model and outputs as they were (the Python model raises before it
     * assigns). */
    FmuResult (*do_step)(void *model, FmuContext *ctx, double t, double h);

    /* outputs finite (optional): nonzero if what the step wrote is finite; NULL: the
     * layer scans every output. */
    int (*outputs_finite)(const void *model, const FmuContext *ctx);

    /* model state: the numbers kept outside ctx->values (initialized models only).
     * size: how many; get: write them; set: restore them on a model initialized from
     * the state's parameters, checking what it gets (FMU_ERROR with why, e.g.
     * "ValueError: model state has 2 numbers, expected 3" -> "FMU state refused: " + why)
     * and changing nothing when it refuses. */
    size_t (*state_size)(const void *model);
    void (*get_state)(const void *model, double *state);
    FmuResult (*set_state)(void *model, FmuContext *ctx, const double *state, size_t n);

    /* terminate (optional): fmi2Terminate accepted (log a summary here). */
    void (*terminate)(void *model, FmuContext *ctx);

    /* reset (optional): fmi2Reset: make the block what `create` makes (cheaper than
     * free + create); NULL: the layer frees the block and creates it anew. */
    FmuResult (*reset)(void *model, FmuContext *ctx);
} FmuModel;

/* The model of this binary (defined in the model's C file). */
extern const FmuModel fmu_model;

/* The reason of a failing hook (printf format: the model's own, never host text as a
 * format; pass host strings as %s arguments). The last call before the return counts. */
void fmu_why(FmuContext *ctx, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* A message to the host's logger, prefixed "<instance name>: " as the Python slave's
 * self.log(f"{self.instance_name}: ..."); '%' is escaped by the layer. */
void fmu_log(FmuContext *ctx, FmuLogLevel level, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Python's repr(float) / format(x, "g") of x into text[FMU_NUMBER_TEXT]; returns text.
 * Locale independent, the same on every platform. */
const char *fmu_repr(double x, char text[FMU_NUMBER_TEXT]);
const char *fmu_g(double x, char text[FMU_NUMBER_TEXT]);

#endif
