/* Numbers as the standalone layer writes them into messages (fmu_repr, fmu_g of
 * fmi2/fmu_text.c): reads one IEEE-754 double per line as 16 hex digits of its bits,
 * prints "<repr> <g>". tests/test_standalone_hostile.py compares with Python's
 * repr(float) and format(x, "g"). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

int main(void)
{
    char line[64], r[FMU_NUMBER_TEXT], g[FMU_NUMBER_TEXT];
    while (fgets(line, sizeof line, stdin)) {
        uint64_t bits = strtoull(line, NULL, 16);
        double x;
        memcpy(&x, &bits, sizeof x);
        printf("%s %s\n", fmu_repr(x, r), fmu_g(x, g));
    }
    return 0;
}
