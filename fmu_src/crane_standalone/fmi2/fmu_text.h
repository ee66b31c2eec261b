/* Text for log messages: a growable buffer, numbers written as Python writes them, and
 * the escaping that makes any bytes safe in front of a host's logger. */
#ifndef CRANE_FMU_TEXT_H
#define CRANE_FMU_TEXT_H

#include <stdarg.h>
#include <stddef.h>

/* A heap string; on out-of-memory it keeps what fitted (a message is never worth a
 * failed call). Start with TextBuf t = {0}; release with text_free. */
typedef struct {
    char *data;
    size_t len, cap;
} TextBuf;

void text_free(TextBuf *t);
const char *text_str(const TextBuf *t);     /* "" while empty */
void text_clear(TextBuf *t);
void text_put(TextBuf *t, const char *s);
void text_putn(TextBuf *t, const char *s, size_t n);
void text_printf(TextBuf *t, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void text_vprintf(TextBuf *t, const char *format, va_list ap);
void text_repr(TextBuf *t, double x);        /* Python repr(float) */
void text_quoted(TextBuf *t, const char *s); /* Python repr(str) of an ASCII name: 'name' */
void text_bytes_repr(TextBuf *t, const unsigned char *b, size_t n); /* Python repr(bytes) */

/* `message` as a logger may print it: '%' doubled (the host may use it as a printf
 * format), control characters and bytes that are not well-formed UTF-8 replaced by '?'. */
void text_escape_for_log(TextBuf *out, const char *message);

#endif
