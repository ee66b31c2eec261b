/* Serialized FMU states: the record of crane_fmi/fmu_state.py (one format for both
 * flavours), little endian, parsed field by field and never trusted:
 *
 *     magic "CRANEFMU" | version u16 | flags u16 | identity 16 bytes | time f64 |
 *     n_values u32 | n_model u32 | values f64[n_values] | model f64[n_model] | crc32 u32
 *
 * The identity is the FMU's own (FmuModel.state_identity, from its GUID), so a state
 * of another FMU, or of another build, is refused by name.
 */
#ifndef CRANE_FMU_STATE_H
#define CRANE_FMU_STATE_H

#include <stddef.h>

#include "fmu_text.h"

#define STATE_INITIALIZED 1u
#define STATE_FAILED 2u
#define STATE_TERMINATED 4u
#define STATE_HEADER_SIZE 44u
#define STATE_CRC_SIZE 4u

/* A parsed record; values and model point into the caller's copy (doubles, native). */
typedef struct {
    double time;
    unsigned flags;
    size_t n_values, n_model;
    double *numbers;                /* n_values + n_model, malloc'ed: state_parsed_free */
} ParsedState;

/* A record for these numbers (malloc'ed, *size bytes), NULL if out of memory. */
unsigned char *state_encode(const unsigned char identity[16], double time, unsigned flags, const double *values,
                            size_t n_values, const double *model, size_t n_model, size_t *size);

/* Parse bytes[size]: 1 and *out filled, or 0 with why (the Python flavour's messages). */
int state_decode(const unsigned char *bytes, size_t size, const unsigned char identity[16], size_t n_values,
                 ParsedState *out, TextBuf *why);

void state_parsed_free(ParsedState *s);

#endif
