/* Runs the shim's host_strings.c on each line of stdin, "MODE HEX" (the argument's
 * bytes in hex), and prints one line per input: "HEX" of the result, or "NULL WHY".
 * Modes: folder (hs_resource_folder), readable (hs_unreadable_for_pythonfmu: "0" or
 * "NULL WHY"), valid (hs_utf8_valid: "1" or "0"), repair (hs_utf8_repaired), escape
 * (hs_percent_escaped). Compiled with ASan and UBSan by tests/test_host_forms.py,
 * which compares every answer with Python's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_strings.h"

static void print_hex(const char *s)
{
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        printf("%02x", *p);
    printf("\n");
}

int main(void)
{
    static char line[1 << 16];
    while (fgets(line, sizeof line, stdin)) {
        char mode[16], why[700];
        const char *hex = strchr(line, ' ');
        size_t n = hex ? strcspn(hex + 1, "\r\n") / 2 : 0;
        char *arg = calloc(n + 1, 1);
        if (!hex || (size_t)(hex - line) >= sizeof mode || !arg)
            return 2;
        memcpy(mode, line, (size_t)(hex - line));
        mode[hex - line] = '\0';
        for (size_t i = 0; i < n; i++) {
            unsigned byte;
            if (sscanf(hex + 1 + 2 * i, "%2x", &byte) != 1)
                return 2;
            arg[i] = (char)byte;
        }
        if (!strcmp(mode, "folder")) {
            char *out = hs_resource_folder(arg, why, sizeof why);
            if (out)
                print_hex(out);
            else
                printf("NULL %s\n", why);
            free(out);
        } else if (!strcmp(mode, "readable")) {
            if (hs_unreadable_for_pythonfmu(arg, why, sizeof why))
                printf("NULL %s\n", why);
            else
                printf("0\n");
        } else if (!strcmp(mode, "valid")) {
            printf("%d\n", hs_utf8_valid(arg));
        } else {
            char *out = !strcmp(mode, "repair") ? hs_utf8_repaired(arg) : hs_percent_escaped(arg);
            if (!out)
                return 2;
            print_hex(out);
            free(out);
        }
        free(arg);
    }
    return 0;
}
