/* Message text: see fmu_text.h. Numbers are written as the Python flavour writes them
 * (repr(float) and format(x, "g")), so that both flavours log the same messages; the
 * digits come from the C library's correctly rounded printf/strtod and the layout is
 * built here, independent of the locale (a host may have set LC_NUMERIC) and of the
 * platform's printf (msvcrt's exponents have three digits). */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* C99 snprintf with correct rounding */
#endif
#include "fmu_text.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

#ifdef __MINGW32__
#define text_strtod __mingw_strtod  /* mingw's own, correctly rounded */
#else
#define text_strtod strtod
#endif

void text_free(TextBuf *t)
{
    free(t->data);
    t->data = NULL;
    t->len = t->cap = 0;
}

const char *text_str(const TextBuf *t) { return t->data ? t->data : ""; }

void text_clear(TextBuf *t)
{
    t->len = 0;
    if (t->data)
        t->data[0] = '\0';
}

/* Room for n more bytes and the terminator; 0 if there is none (out of memory). */
static int reserve(TextBuf *t, size_t n)
{
    if (t->len + n + 1 <= t->cap)
        return 1;
    size_t cap = t->cap ? t->cap : 128;
    while (cap < t->len + n + 1) {
        if (cap > ((size_t)-1) / 2)
            return 0;
        cap *= 2;
    }
    char *grown = realloc(t->data, cap);
    if (!grown)
        return 0;
    t->data = grown;
    t->cap = cap;
    return 1;
}

void text_putn(TextBuf *t, const char *s, size_t n)
{
    if (!reserve(t, n)) {          /* keep what fits */
        if (t->cap == 0)
            return;
        n = t->cap - 1 - t->len;
    }
    memcpy(t->data + t->len, s, n);
    t->len += n;
    t->data[t->len] = '\0';
}

void text_put(TextBuf *t, const char *s) { text_putn(t, s, strlen(s)); }

void text_vprintf(TextBuf *t, const char *format, va_list ap)
{
    char small[256];
    va_list again;
    va_copy(again, ap);
    int n = vsnprintf(small, sizeof small, format, ap);
    if (n < 0) {
        va_end(again);
        return;
    }
    if ((size_t)n < sizeof small) {
        text_putn(t, small, (size_t)n);
    } else if (reserve(t, (size_t)n)) {
        vsnprintf(t->data + t->len, (size_t)n + 1, format, again);
        t->len += (size_t)n;
    } else {
        text_putn(t, small, sizeof small - 1);
    }
    va_end(again);
}

void text_printf(TextBuf *t, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    text_vprintf(t, format, ap);
    va_end(ap);
}

/* ---- numbers --------------------------------------------------------------------- */

/* The significant digits of x (> 0, finite) rounded to `precision` digits, without
 * trailing zeros, and the decimal exponent of the first digit. */
static void digits_of(double x, int precision, char digits[20], int *exponent)
{
    char buf[64];
    snprintf(buf, sizeof buf, "%.*e", precision - 1, x);
    int n = 0;
    const char *p = buf;
    for (; *p && *p != 'e' && *p != 'E'; p++)   /* skips the locale's decimal point */
        if (*p >= '0' && *p <= '9' && n < 19)
            digits[n++] = *p;
    while (n > 1 && digits[n - 1] == '0')
        n--;
    digits[n] = '\0';
    *exponent = (*p == 'e' || *p == 'E') ? atoi(p + 1) : 0;
}

/* The shortest digits that read back as x: what Python's repr prints. */
static void shortest_digits(double x, char digits[20], int *exponent)
{
    char buf[64];
    for (int precision = 1; precision <= 17; precision++) {
        snprintf(buf, sizeof buf, "%.*e", precision - 1, x);
        if (precision == 17 || text_strtod(buf, NULL) == x) {
            digits_of(x, precision, digits, exponent);
            return;
        }
    }
}

static int special(TextBuf *t, double x)
{
    if (isnan(x)) {
        text_put(t, "nan");
        return 1;
    }
    if (isinf(x)) {
        text_put(t, x < 0 ? "-inf" : "inf");
        return 1;
    }
    return 0;
}

static void put_exponent(TextBuf *t, int e)
{
    text_printf(t, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
}

/* digits (d1 d2 ...) with the point after `point` digits (may be <= 0 or > n). */
static void put_fixed(TextBuf *t, const char *digits, int point, int dot_zero)
{
    int n = (int)strlen(digits);
    if (point <= 0) {
        text_put(t, "0.");
        for (int i = 0; i < -point; i++)
            text_put(t, "0");
        text_put(t, digits);
    } else if (point >= n) {
        text_put(t, digits);
        for (int i = n; i < point; i++)
            text_put(t, "0");
        if (dot_zero)
            text_put(t, ".0");
    } else {
        text_putn(t, digits, (size_t)point);
        text_put(t, ".");
        text_put(t, digits + point);
    }
}

static void put_scientific(TextBuf *t, const char *digits, int exponent)
{
    text_putn(t, digits, 1);
    if (digits[1]) {
        text_put(t, ".");
        text_put(t, digits + 1);
    }
    put_exponent(t, exponent);
}

void text_repr(TextBuf *t, double x)
{
    char digits[20];
    int exponent;
    if (special(t, x))
        return;
    if (signbit(x))
        text_put(t, "-");
    x = fabs(x);
    if (x == 0.0) {
        text_put(t, "0.0");
        return;
    }
    shortest_digits(x, digits, &exponent);
    /* Python (format_float_short, repr): fixed for -4 < decpt <= 16, decpt = exponent + 1 */
    if (exponent >= -4 && exponent < 16)
        put_fixed(t, digits, exponent + 1, 1);
    else
        put_scientific(t, digits, exponent);
}

/* format(x, "g"): 6 significant digits, fixed for -4 <= exponent < 6, no trailing zeros */
static void text_g(TextBuf *t, double x)
{
    char digits[20];
    int exponent;
    if (special(t, x))
        return;
    if (signbit(x))
        text_put(t, "-");
    x = fabs(x);
    if (x == 0.0) {
        text_put(t, "0");
        return;
    }
    digits_of(x, 6, digits, &exponent);
    if (exponent >= -4 && exponent < 6)
        put_fixed(t, digits, exponent + 1, 0);
    else
        put_scientific(t, digits, exponent);
}

static const char *into(TextBuf *t, char text[FMU_NUMBER_TEXT])
{
    snprintf(text, FMU_NUMBER_TEXT, "%s", text_str(t));
    text_free(t);
    return text;
}

const char *fmu_repr(double x, char text[FMU_NUMBER_TEXT])
{
    TextBuf t = {0};
    text_repr(&t, x);
    return into(&t, text);
}

const char *fmu_g(double x, char text[FMU_NUMBER_TEXT])
{
    TextBuf t = {0};
    text_g(&t, x);
    return into(&t, text);
}

/* ---- strings and bytes ----------------------------------------------------------- */

void text_quoted(TextBuf *t, const char *s)
{
    text_put(t, "'");
    text_put(t, s);
    text_put(t, "'");
}

void text_bytes_repr(TextBuf *t, const unsigned char *b, size_t n)
{
    int has_single = memchr(b, '\'', n) != NULL, has_double = memchr(b, '"', n) != NULL;
    char quote = (has_single && !has_double) ? '"' : '\'';
    text_printf(t, "b%c", quote);
    for (size_t i = 0; i < n; i++) {
        unsigned char c = b[i];
        if (c == (unsigned char)quote || c == '\\')
            text_printf(t, "\\%c", c);
        else if (c == '\t')
            text_put(t, "\\t");
        else if (c == '\n')
            text_put(t, "\\n");
        else if (c == '\r')
            text_put(t, "\\r");
        else if (c < 0x20 || c >= 0x7f)
            text_printf(t, "\\x%02x", c);
        else
            text_putn(t, (const char *)&c, 1);
    }
    text_printf(t, "%c", quote);
}

/* Length of the well-formed UTF-8 sequence at s (2..4), or 0. */
static int utf8_sequence(const unsigned char *s)
{
    unsigned char c = s[0];
    int n;
    unsigned int cp;
    if (c >= 0xc2 && c <= 0xdf)
        n = 2, cp = c & 0x1f;
    else if (c >= 0xe0 && c <= 0xef)
        n = 3, cp = c & 0x0f;
    else if (c >= 0xf0 && c <= 0xf4)
        n = 4, cp = c & 0x07;
    else
        return 0;
    for (int i = 1; i < n; i++) {
        if ((s[i] & 0xc0) != 0x80)     /* also stops at the terminator */
            return 0;
        cp = (cp << 6) | (s[i] & 0x3f);
    }
    if ((n == 3 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff)))
        return 0;                       /* overlong, surrogate or beyond Unicode */
    return n;
}

void text_escape_for_log(TextBuf *out, const char *message)
{
    const unsigned char *s = (const unsigned char *)message;
    while (*s) {
        if (*s == '%') {
            text_put(out, "%%");
            s++;
        } else if (*s >= 0x20 && *s < 0x7f) {
            text_putn(out, (const char *)s, 1);
            s++;
        } else {
            int n = *s >= 0x80 ? utf8_sequence(s) : 0;
            if (n) {
                text_putn(out, (const char *)s, (size_t)n);
                s += n;
            } else {
                text_put(out, "?");
                s++;
            }
        }
    }
}
