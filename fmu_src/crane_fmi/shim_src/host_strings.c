/* Strings a host hands fmi2Instantiate, made into what pythonfmu 0.7.0 can take
 * (host_strings.h says which of its behaviours each answers). */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* C99 snprintf: always terminated */
#endif
#include "host_strings.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define IS_SEPARATOR(c) ((c) == '/' || (c) == '\\')
#else
#define IS_SEPARATOR(c) ((c) == '/')
#endif

static char *copy_of(const char *s, size_t n)
{
    char *out = malloc(n + 1);
    if (out) {
        memcpy(out, s, n);
        out[n] = '\0';
    }
    return out;
}

static int ascii_lower(int c) { return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c; }
static int is_alpha(int c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

static int same_ascii(const char *a, const char *b, size_t n)       /* case-insensitive */
{
    for (size_t i = 0; i < n; i++)
        if (ascii_lower((unsigned char)a[i]) != ascii_lower((unsigned char)b[i]))
            return 0;
    return 1;
}

/* Length of the URI scheme at the start of s (RFC 3986: ALPHA *(ALPHA / DIGIT / "+" /
 * "-" / ".") ":"), 0 if there is none. */
static size_t scheme_length(const char *s)
{
    size_t n = 0;
    if (!is_alpha((unsigned char)s[0]))
        return 0;
    while (is_alpha((unsigned char)s[n]) || (s[n] >= '0' && s[n] <= '9') || s[n] == '+' || s[n] == '-' ||
           s[n] == '.')
        n++;
    return s[n] == ':' ? n : 0;
}

static int hex_value(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    c = ascii_lower(c);
    return c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

/* path with %XX decoded: NULL (why written) where a '%' is not followed by two hex
 * digits or encodes a NUL byte. */
static char *percent_decoded(const char *path, char *why, size_t why_size)
{
    size_t n = strlen(path), j = 0;
    char *out = malloc(n + 1);
    if (!out) {
        snprintf(why, why_size, "out of memory");
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        if (path[i] != '%') {
            out[j++] = path[i];
            continue;
        }
        int hi = hex_value((unsigned char)path[i + 1]);                  /* NUL: -1 */
        int lo = hi >= 0 ? hex_value((unsigned char)path[i + 2]) : -1;
        if (hi < 0 || lo < 0 || (hi == 0 && lo == 0)) {
            snprintf(why, why_size, "has a malformed percent-encoding at \"%.3s\" (RFC 3986: %%XX, "
                     "two hex digits, not %%00)", path + i);
            free(out);
            return NULL;
        }
        out[j++] = (char)(hi * 16 + lo);
        i += 2;
    }
    out[j] = '\0';
    return out;
}

/* The path part of a file URI (after "file:"), its authority checked, or NULL. */
static const char *file_uri_path(const char *rest, char *why, size_t why_size)
{
    if (rest[0] == '/' && rest[1] == '/') {
        const char *host = rest + 2, *end = strchr(host, '/');
        size_t len = end ? (size_t)(end - host) : strlen(host);
        if (len == 0 || (len == 9 && same_ascii(host, "localhost", 9))) {
            if (!end)
                snprintf(why, why_size, "names no folder");
            return end;
        }
#ifdef _WIN32
        if (len == 2 && is_alpha((unsigned char)host[0]) && host[1] == ':')
            return host;                /* file://C:/temp/MyFMU/resources, FMI 2.0's own example */
        return rest;                    /* a share: //server/share/... */
#else
        snprintf(why, why_size, "names the host \"%.*s\": only folders of this machine are read "
                 "(file:///path or file://localhost/path)", (int)(len > 100 ? 100 : len), host);
        return NULL;
#endif
    }
    if (rest[0] == '/')
        return rest;                    /* file:/path (RFC 8089: no authority) */
    snprintf(why, why_size, "is not an absolute file URI (file:///path, file:/path or file://localhost/path)");
    return NULL;
}

char *hs_resource_folder(const char *location, char *why, size_t why_size)
{
    char *folder;
    size_t scheme;
    if (!location || !why || why_size == 0) {
        if (why && why_size)
            snprintf(why, why_size, "no fmuResourceLocation");
        return NULL;
    }
    why[0] = '\0';
    scheme = scheme_length(location);
    if (scheme == 4 && same_ascii(location, "file", 4)) {
        const char *path = file_uri_path(location + 5, why, why_size);
        if (!path)
            return NULL;
        folder = percent_decoded(path, why, why_size);
        if (!folder)
            return NULL;
#ifdef _WIN32
        if (folder[0] == '/' && is_alpha((unsigned char)folder[1]) && folder[2] == ':')
            memmove(folder, folder + 1, strlen(folder));     /* /C:/temp -> C:/temp */
#endif
    } else if (scheme >= 2) {           /* one letter is a Windows drive, not a scheme */
        snprintf(why, why_size, "is not a file URI: only file URIs and paths name a folder this FMU reads");
        return NULL;
    } else {
        folder = copy_of(location, strlen(location));      /* a plain path, as it is */
        if (!folder) {
            snprintf(why, why_size, "out of memory");
            return NULL;
        }
    }
    size_t n = strlen(folder);
    while (n > 1 && IS_SEPARATOR(folder[n - 1])) {
#ifdef _WIN32
        if (n == 3 && folder[1] == ':')
            break;                      /* C:/ */
#endif
        folder[--n] = '\0';
    }
    if (n == 0) {
        snprintf(why, why_size, "names no folder");
        free(folder);
        return NULL;
    }
    return folder;
}

/* Bytes of the UTF-8 sequence at p and whether it is complete and well-formed: a
 * maximal ill-formed subsequence is the lead byte and the continuation bytes that fit
 * (Unicode 15, 3.9, table 3-7), at least one byte. */
static size_t utf8_sequence(const unsigned char *p, int *valid)
{
    unsigned char lo = 0x80, hi = 0xBF;
    size_t need;
    *valid = 0;
    if (p[0] < 0x80) {
        *valid = 1;
        return 1;
    }
    if (p[0] >= 0xC2 && p[0] <= 0xDF)
        need = 1;
    else if (p[0] >= 0xE0 && p[0] <= 0xEF) {
        need = 2;
        lo = p[0] == 0xE0 ? 0xA0 : 0x80;
        hi = p[0] == 0xED ? 0x9F : 0xBF;    /* no surrogates */
    } else if (p[0] >= 0xF0 && p[0] <= 0xF4) {
        need = 3;
        lo = p[0] == 0xF0 ? 0x90 : 0x80;
        hi = p[0] == 0xF4 ? 0x8F : 0xBF;    /* nothing above U+10FFFF */
    } else
        return 1;                           /* a continuation byte, C0, C1, F5-FF */
    if (p[1] < lo || p[1] > hi)
        return 1;
    for (size_t k = 2; k <= need; k++)
        if (p[k] < 0x80 || p[k] > 0xBF)
            return k;
    *valid = 1;
    return need + 1;
}

int hs_utf8_valid(const char *s)
{
    const unsigned char *p = (const unsigned char *)s;
    int valid;
    if (!s)
        return 0;
    while (*p) {
        p += utf8_sequence(p, &valid);
        if (!valid)
            return 0;
    }
    return 1;
}

char *hs_utf8_repaired(const char *s)
{
    const unsigned char *p = (const unsigned char *)(s ? s : "");
    char *out = malloc(3 * strlen((const char *)p) + 1), *o = out;     /* each byte at most U+FFFD */
    int valid;
    if (!out)
        return NULL;
    while (*p) {
        size_t n = utf8_sequence(p, &valid);
        if (valid)
            memcpy(o, p, n), o += n;
        else
            memcpy(o, "\xEF\xBF\xBD", 3), o += 3;
        p += n;
    }
    *o = '\0';
    return out;
}

char *hs_percent_escaped(const char *s)
{
    const char *p = s ? s : "";
    char *out = malloc(2 * strlen(p) + 1), *o = out;
    if (!out)
        return NULL;
    for (; *p; p++) {
        if (*p == '%')
            *o++ = '%';
        *o++ = *p;
    }
    *o = '\0';
    return out;
}

/* 0 if file opens for reading: its first line (up to '\n', as std::getline reads it)
 * in line if line_size > 0; else 1, why written. */
static int first_line(const char *file, char *line, size_t line_size, char *why, size_t why_size)
{
    FILE *f = fopen(file, "rb");
    size_t n = 0;
    int c;
    if (!f) {
        snprintf(why, why_size, "%.400s %s", file, errno == ENOENT ? "does not exist" : "cannot be read");
        return 1;
    }
    while (line_size && (c = fgetc(f)) != EOF && c != '\n' && n + 1 < line_size)
        line[n++] = (char)c;
    if (line_size)
        line[n] = '\0';
    fclose(f);
    return 0;
}

int hs_unreadable_for_pythonfmu(const char *folder, char *why, size_t why_size)
{
    char module[256], *file;
    size_t n;
    if (!hs_utf8_valid(folder)) {
        snprintf(why, why_size, "the folder %.400s is not UTF-8: pythonfmu 0.7.0 hands it to Python as "
                 "UTF-8", folder ? folder : "(NULL)");
        return 1;
    }
    if (strstr(folder, "%20") || strstr(folder, "file://")) {
        snprintf(why, why_size, "the folder %.400s holds \"%s\", which pythonfmu 0.7.0 rewrites (it turns "
                 "%%20 into a space and cuts out file://): extract the FMU elsewhere",
                 folder, strstr(folder, "%20") ? "%20" : "file://");
        return 1;
    }
    n = strlen(folder);
    file = malloc(n + sizeof "/slavemodule.txt" + sizeof module + 3);
    if (!file) {
        snprintf(why, why_size, "out of memory");
        return 1;
    }
    sprintf(file, "%s/slavemodule.txt", folder);
    if (first_line(file, module, sizeof module, why, why_size)) {
        free(file);
        return 1;
    }
    if (!module[0] || !hs_utf8_valid(module) || strlen(module) + 1 >= sizeof module) {
        snprintf(why, why_size, "%.400s names no slave module", file);
        free(file);
        return 1;
    }
    sprintf(file, "%s/%s.py", folder, module);
    int unreadable = first_line(file, NULL, 0, why, why_size);
    free(file);
    return unreadable;
}
