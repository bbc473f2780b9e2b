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

/* The options of the hosts: --model-exchange, --logging-off, --steps N, --step-size H,
 * --real VR[,VR...]; where `extended` (fmi2_host) also --threads, --leave-alive and
 * --instances K (1..1000). */
typedef struct {
    int model_exchange, logging, threads, leave_alive, nvr;
    long steps, count;
    double step_size;
    unsigned int vr[256];
} Options;

/* argv's leading options into `o` (after the defaults: logging on, 10 steps of 0.1 s, one
 * instance); the index of the first argument after them, or -1 on a usage error. */
static int parse_options(int argc, char **argv, int extended, Options *o)
{
    char *end;
    int i = 1;
    *o = (Options){.logging = 1, .steps = 10, .step_size = 0.1, .count = 1};
    for (; i < argc && strncmp(argv[i], "--", 2) == 0; ++i) {
        const char *opt = argv[i];
        if (strcmp(opt, "--logging-off") == 0) {
            o->logging = 0;
            continue;
        }
        if (strcmp(opt, "--model-exchange") == 0) {
            o->model_exchange = 1;
            continue;
        }
        if (extended && strcmp(opt, "--threads") == 0) {
            o->threads = 1;
            continue;
        }
        if (extended && strcmp(opt, "--leave-alive") == 0) {
            o->leave_alive = 1;
            continue;
        }
        if (i + 1 == argc)
            return -1;
        const char *value = argv[++i];
        if (strcmp(opt, "--steps") == 0) {
            o->steps = strtol(value, &end, 10);
            if (*end || end == value || o->steps < 0)
                return -1;
        } else if (strcmp(opt, "--step-size") == 0) {
            o->step_size = strtod(value, &end);
            if (*end || end == value || !(o->step_size > 0))
                return -1;
        } else if (extended && strcmp(opt, "--instances") == 0) {
            o->count = strtol(value, &end, 10);
            if (*end || end == value || o->count < 1 || o->count > 1000)
                return -1;
        } else if (strcmp(opt, "--real") == 0) {
            if ((o->nvr = value_references(value, o->vr, 256)) < 0)
                return -1;
        } else
            return -1;
    }
    return i;
}

#endif
