/* Strings a host hands fmi2Instantiate, made into what pythonfmu 0.7.0's wrapper can
 * take (crane_fmi/pythonfmu_compat.py lists the wrapper's behaviours):
 *  - it strips only "file://" from fmuResourceLocation and decodes only "%20", then
 *    reads slavemodule.txt there and calls a NULL class when that fails;
 *  - it builds Python strings from the instance name and the folder with
 *    Py_BuildValue("s"), which fails on bytes that are not UTF-8 (and then crashes);
 *  - it passes the slave's messages to the host's logger, which may treat them as
 *    printf formats (FMI 2.0, 2.1.5).
 * No state: every result is malloc'd (the caller frees it) or written to the caller's
 * buffer. */
#ifndef HOST_STRINGS_H
#define HOST_STRINGS_H

#include <stddef.h>

/* The folder fmuResourceLocation names, as a path: a file URI in any of its valid
 * forms (file:/p, file:///p, file://localhost/p, percent-encoded, with trailing
 * slashes) or a plain path. NULL with the reason in why (why_size bytes) where it
 * names no local folder or is out of memory. */
char *hs_resource_folder(const char *location, char *why, size_t why_size);

/* 0 if pythonfmu can load the slave from folder (UTF-8, neither "%20" nor "file://"
 * in it, slavemodule.txt naming a module whose file opens); else 1, why written. */
int hs_unreadable_for_pythonfmu(const char *folder, char *why, size_t why_size);

/* 1 if s is UTF-8 as Python's strict decoder reads it (no overlong forms, no
 * surrogates, nothing above U+10FFFF), else 0. */
int hs_utf8_valid(const char *s);

/* s with each maximal ill-formed UTF-8 subsequence replaced by U+FFFD, as Python's
 * bytes.decode("utf-8", "replace"); NULL if out of memory. */
char *hs_utf8_repaired(const char *s);

/* s with every '%' doubled (a printf format that prints s); NULL if out of memory. */
char *hs_percent_escaped(const char *s);

#endif
