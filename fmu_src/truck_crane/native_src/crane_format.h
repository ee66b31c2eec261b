/* Numbers as Python prints them, so that C messages equal the Python model's. */
#ifndef CRANE_FORMAT_H
#define CRANE_FORMAT_H

#include <stddef.h>

/* repr(float(x)): the shortest digits that read back as x, Python's layout
 * ("0.5", "3.0", "1e-05", "1.5e+16", "nan", "inf", "-inf"). Returns buf. */
char *crane_repr(double x, char *buf, size_t n);

#define CRANE_REPR_MAX 32      /* enough for any double */

#endif
