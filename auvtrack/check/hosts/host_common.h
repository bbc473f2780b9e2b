/* What the C hosts of auvtrack check share (fmi2_host.c, fmi3_host.c): reading
 * modelDescription.xml (a plain string search for an attribute) and --real's list of value
 * references. Static functions, included by each host (one translation unit each). */
#ifndef AUVTRACK_HOST_COMMON_H
#define AUVTRACK_HOST_COMMON_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The value of attribute `name` at or after `from` in `xml` (single or double quotes). */
static int attribute(const char *xml, const char *from, const char *name, char *out, size_t n)
{
    size_t len = strlen(name);
    for (const char *p = strstr(from, name); p != NULL; p = strstr(p + 1, name)) {
        const char *q = p + len;
        if (p == xml || !strchr(" \t\r\n", p[-1]))
            continue;
        while (*q && strchr(" \t\r\n", *q))
            ++q;
        if (*q++ != '=')
            continue;
        while (*q && strchr(" \t\r\n", *q))
            ++q;
        if (*q != '"' && *q != '\'')
            continue;
        const char *end = strchr(q + 1, *q);
        if (end == NULL || (size_t)(end - q - 1) >= n)
            return 0;
        memcpy(out, q + 1, (size_t)(end - q - 1));
        out[end - q - 1] = '\0';
        return 1;
    }
    return 0;
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long size;
    if (f == NULL)
        return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0
        && (text = malloc((size_t)size + 1)) != NULL) {
        text[fread(text, 1, (size_t)size, f)] = '\0';
    }
    fclose(f);
    return text;
}

/* VR[,VR...] into vr[] (at most max); the count, -1 when malformed. */
static int value_references(const char *text, unsigned int *vr, int max)
{
    int n = 0;
    char *end;
    for (const char *p = text;; p = end + 1) {
        unsigned long v = strtoul(p, &end, 10);
        if (end == p || (*end && *end != ',') || n == max)
            return -1;
        vr[n++] = (unsigned int)v;
        if (!*end)
            return n;
    }
}

#endif
