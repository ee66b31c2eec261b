/* repr(float) in C: Python's float_repr_style 'short' (David Gay's shortest digits,
 * here found by trying 1..17 significant digits), laid out as Python's repr: fixed
 * notation for decimal exponents -4..15, with ".0" on integers; else d.ddde+XX. */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include "crane_format.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

char *crane_repr(double x, char *buf, size_t n)
{
    char sci[40], digits[24], out[48];
    int prec, exp10, nd, i, k;
    char *e;

    if (buf == NULL || n == 0)
        return buf;
    if (isnan(x)) {
        snprintf(buf, n, "nan");
        return buf;
    }
    if (isinf(x)) {
        snprintf(buf, n, x > 0 ? "inf" : "-inf");
        return buf;
    }
    for (prec = 1; prec <= 17; prec++) {
        snprintf(sci, sizeof sci, "%.*e", prec - 1, x);
        if (strtod(sci, NULL) == x)
            break;
    }
    /* sci = [-]d[.ddd]e[+-]XX: split into digits and exponent */
    e = strchr(sci, 'e');
    exp10 = atoi(e + 1);
    nd = 0;
    for (i = 0; sci + i < e; i++)
        if (sci[i] >= '0' && sci[i] <= '9')
            digits[nd++] = sci[i];
    while (nd > 1 && digits[nd - 1] == '0')
        nd--;                                 /* "1.0e+00" -> "1" */
    digits[nd] = '\0';
    k = 0;
    if (x < 0 || (x == 0 && signbit(x)))
        out[k++] = '-';
    if (exp10 >= -4 && exp10 < 16) {
        if (exp10 < 0) {
            out[k++] = '0';
            out[k++] = '.';
            for (i = 0; i < -exp10 - 1; i++)
                out[k++] = '0';
            for (i = 0; i < nd; i++)
                out[k++] = digits[i];
        } else {
            for (i = 0; i <= exp10; i++)
                out[k++] = i < nd ? digits[i] : '0';
            out[k++] = '.';
            if (nd > exp10 + 1)
                for (i = exp10 + 1; i < nd; i++)
                    out[k++] = digits[i];
            else
                out[k++] = '0';
        }
        out[k] = '\0';
    } else {
        out[k++] = digits[0];
        if (nd > 1) {
            out[k++] = '.';
            for (i = 1; i < nd; i++)
                out[k++] = digits[i];
        }
        snprintf(out + k, sizeof out - (size_t)k, "e%c%02d", exp10 < 0 ? '-' : '+', abs(exp10));
    }
    snprintf(buf, n, "%s", out);
    return buf;
}
