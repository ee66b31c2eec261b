/* Serialized FMU states: see fmu_state.h; the messages are crane_fmi/fmu_state.py's. */
#include "fmu_state.h"

#include "fmu_model.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const unsigned char MAGIC[8] = {'C', 'R', 'A', 'N', 'E', 'F', 'M', 'U'};
#define FORMAT_VERSION 1u
#define MAX_NUMBERS (1u << 20)      /* no real state comes near: a crafted header stays harmless */

/* zlib's CRC-32 (reflected, polynomial 0xEDB88320), bit by bit: states are small. */
static uint32_t crc32_of(const unsigned char *b, size_t n)
{
    uint32_t crc = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        crc ^= b[i];
        for (int k = 0; k < 8; k++)
            crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return crc ^ 0xffffffffu;
}

static void put_u16(unsigned char *p, unsigned v) { p[0] = (unsigned char)v, p[1] = (unsigned char)(v >> 8); }

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put_f64(unsigned char *p, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(bits >> (8 * i));
}

static unsigned get_u16(const unsigned char *p) { return (unsigned)p[0] | ((unsigned)p[1] << 8); }

static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)p[i] << (8 * i);
    return v;
}

static double get_f64(const unsigned char *p)
{
    uint64_t bits = 0;
    double x;
    for (int i = 0; i < 8; i++)
        bits |= (uint64_t)p[i] << (8 * i);
    memcpy(&x, &bits, sizeof x);
    return x;
}

unsigned char *state_encode(const unsigned char identity[16], double time, unsigned flags, const double *values,
                            size_t n_values, const double *model, size_t n_model, size_t *size)
{
    if (n_values > MAX_NUMBERS || n_model > MAX_NUMBERS)
        return NULL;
    size_t n = STATE_HEADER_SIZE + 8 * (n_values + n_model) + STATE_CRC_SIZE;
    unsigned char *b = malloc(n), *p;
    if (!b)
        return NULL;
    memcpy(b, MAGIC, 8);
    put_u16(b + 8, FORMAT_VERSION);
    put_u16(b + 10, flags);
    memcpy(b + 12, identity, 16);
    put_f64(b + 28, time);
    put_u32(b + 36, (uint32_t)n_values);
    put_u32(b + 40, (uint32_t)n_model);
    p = b + STATE_HEADER_SIZE;
    for (size_t i = 0; i < n_values; i++, p += 8)
        put_f64(p, values[i]);
    for (size_t i = 0; i < n_model; i++, p += 8)
        put_f64(p, model[i]);
    put_u32(p, crc32_of(b, n - STATE_CRC_SIZE));
    *size = n;
    return b;
}

int state_decode(const unsigned char *bytes, size_t size, const unsigned char identity[16], size_t n_values,
                 ParsedState *out, TextBuf *why)
{
    memset(out, 0, sizeof *out);
    if (size < STATE_HEADER_SIZE + STATE_CRC_SIZE) {
        text_printf(why, "%lu bytes, shorter than the %u-byte header of a serialized state", (unsigned long)size,
                    STATE_HEADER_SIZE + STATE_CRC_SIZE);
        return 0;
    }
    if (memcmp(bytes, MAGIC, 8) != 0) {
        text_put(why, "not a serialized state of this FMU (starts with ");
        text_bytes_repr(why, bytes, 8);
        text_put(why, ")");
        return 0;
    }
    unsigned version = get_u16(bytes + 8), flags = get_u16(bytes + 10);
    if (version != FORMAT_VERSION) {
        text_printf(why, "state format version %u, this FMU reads version %u", version, FORMAT_VERSION);
        return 0;
    }
    if (memcmp(bytes + 12, identity, 16) != 0) {
        text_put(why, "state of another FMU (its identity does not match this FMU's variables)");
        return 0;
    }
    double time = get_f64(bytes + 28);
    uint32_t n_val = get_u32(bytes + 36), n_model = get_u32(bytes + 40);
    if (n_val != n_values || n_model > MAX_NUMBERS) {
        text_printf(why, "state holds %lu values and %lu model numbers; this FMU has %lu values",
                    (unsigned long)n_val, (unsigned long)n_model, (unsigned long)n_values);
        return 0;
    }
    size_t expected = STATE_HEADER_SIZE + 8 * ((size_t)n_val + n_model) + STATE_CRC_SIZE;
    if (size != expected) {
        text_printf(why, "state is %lu bytes, its header says %lu (truncated or padded)", (unsigned long)size,
                    (unsigned long)expected);
        return 0;
    }
    if (get_u32(bytes + expected - STATE_CRC_SIZE) != crc32_of(bytes, expected - STATE_CRC_SIZE)) {
        text_put(why, "state checksum does not match (altered bytes)");
        return 0;
    }
    if (flags & ~(STATE_INITIALIZED | STATE_FAILED | STATE_TERMINATED)) {
        text_printf(why, "unknown state flags %#x", flags);
        return 0;
    }
    size_t count = (size_t)n_val + n_model;
    double *numbers = malloc((count ? count : 1) * sizeof *numbers);
    if (!numbers) {
        text_put(why, "MemoryError: out of memory");
        return 0;
    }
    for (size_t i = 0; i < count; i++)
        numbers[i] = get_f64(bytes + STATE_HEADER_SIZE + 8 * i);
    if (!isfinite(time)) {
        char t[40];
        free(numbers);
        text_printf(why, "state time %s is not finite", fmu_repr(time, t));
        return 0;
    }
    out->time = time;
    out->flags = flags;
    out->n_values = n_val;
    out->n_model = n_model;
    out->numbers = numbers;
    return 1;
}

void state_parsed_free(ParsedState *s)
{
    free(s->numbers);
    s->numbers = NULL;
}
