/* The protocol between an FMU's binary in a host (fmi2_worker_client.c) and the FMU's worker
 * process (fmi2_worker.c, binaries/linux64/auvtrack_fmu_worker), over one SOCK_STREAM
 * socketpair per instance (docs/design.md, "The worker process").
 *
 * Every message is a frame: u32 kind, u32 payload length, payload. The host sends one
 * request frame (kind = an OP_* code) and reads frames until the reply: any number of
 * FRAME_LOG frames (i32 status, str category, str text: a message the FMU logged during the
 * call, handed to the host's logger as it arrives), then one FRAME_REPLY (i32 status, then
 * the call's results). Integers are the machine's own (both ends are one machine, one
 * build); a str is u32 length + bytes + NUL, length WIRE_NULL for a NULL pointer; an array
 * argument that the host passed as NULL is sent as u32 0 (present: 1, then the values), so
 * that the FMU itself answers a NULL as it does in-process.
 */
#ifndef AUVTRACK_FMI2_WORKER_H
#define AUVTRACK_FMI2_WORKER_H

#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "fmi2_binary.h"

#define AUVTRACK_WORKER_EXECUTABLE "auvtrack_fmu_worker"
#define AUVTRACK_WORKER_FD 3          /* the worker's end of the socketpair */
#define WIRE_NULL 0xFFFFFFFFu

enum {
    OP_INSTANTIATE = 1, OP_FREE_INSTANCE, OP_SET_DEBUG_LOGGING, OP_SETUP_EXPERIMENT,
    OP_ENTER_INITIALIZATION_MODE, OP_EXIT_INITIALIZATION_MODE, OP_TERMINATE, OP_RESET,
    OP_GET_REAL, OP_GET_INTEGER, OP_GET_BOOLEAN, OP_GET_STRING,
    OP_SET_REAL, OP_SET_INTEGER, OP_SET_BOOLEAN, OP_SET_STRING,
    OP_GET_FMU_STATE, OP_SET_FMU_STATE, OP_FREE_FMU_STATE, OP_SERIALIZED_FMU_STATE_SIZE,
    OP_SERIALIZE_FMU_STATE, OP_DESERIALIZE_FMU_STATE, OP_DO_STEP, OP_GET_STATUS,
    OP_COUNT
};
enum { FRAME_REPLY = 0x7265706c, FRAME_LOG = 0x6c6f6721 };

/* An FMU state in a request: the worker's pointer, 0 for NULL, WIRE_FOREIGN_STATE for a
 * pointer that is not a state of this instance (the worker passes the FMU a pointer to
 * zeros, which the FMU refuses with its own message, as in-process). */
#define WIRE_FOREIGN_STATE 1u

/* fmi2_worker_client.c: the runtime whose every call goes to a worker process started for
 * each instance; BINARY is the FMU's <model>.so (the worker, AUVTRACK_WORKER_EXECUTABLE,
 * is beside it). NULL if the worker cannot be found, ERROR then says why. */
const AuvtrackRuntime *auvtrack_worker_runtime(const char *binary, char *error, size_t size);

/* ---- a growable byte buffer: written with put_*, read with get_* ---------------------------- */

typedef struct {
    char *data;
    size_t len, cap;   /* bytes held, allocated */
    size_t pos;        /* read position */
    size_t end;        /* a received frame's end (0: read up to len) */
    int bad;           /* a get_* ran past the end, or an allocation failed */
} Wire;

static inline void *wire_room(Wire *w, size_t n)
{
    if (w->len + n > w->cap) {
        size_t cap = w->cap ? w->cap : 256;
        char *grown;
        while (cap < w->len + n)
            cap *= 2;
        if (!(grown = realloc(w->data, cap))) {
            w->bad = 1;
            return NULL;
        }
        w->data = grown;
        w->cap = cap;
    }
    w->len += n;
    return w->data + w->len - n;
}

static inline void put(Wire *w, const void *p, size_t n)
{
    void *at = wire_room(w, n);
    if (at && n)
        memcpy(at, p, n);
}

static inline void put_u32(Wire *w, uint32_t v) { put(w, &v, sizeof v); }
static inline void put_i32(Wire *w, int32_t v) { put(w, &v, sizeof v); }
static inline void put_u64(Wire *w, uint64_t v) { put(w, &v, sizeof v); }
static inline void put_f64(Wire *w, double v) { put(w, &v, sizeof v); }

static inline void put_str(Wire *w, const char *s)
{
    if (!s) {
        put_u32(w, WIRE_NULL);
        return;
    }
    size_t n = strlen(s);
    put_u32(w, (uint32_t)n);
    put(w, s, n + 1);
}

/* Start a frame of KIND (the length is filled in by wire_end). */
static inline void wire_begin(Wire *w, uint32_t kind)
{
    w->len = w->pos = w->end = 0;
    w->bad = 0;
    put_u32(w, kind);
    put_u32(w, 0);
}

static inline void wire_end(Wire *w)
{
    if (!w->bad) {
        uint32_t n = (uint32_t)(w->len - 8);
        memcpy(w->data + 4, &n, sizeof n);
    }
}

static inline const void *get(Wire *w, size_t n)
{
    if (w->bad || w->pos + n > (w->end ? w->end : w->len)) {
        w->bad = 1;
        return NULL;
    }
    w->pos += n;
    return w->data + w->pos - n;
}

#define WIRE_GETTER(NAME, TYPE)                                                             \
    static inline TYPE NAME(Wire *w)                                                      \
    {                                                                                     \
        TYPE v = 0;                                                                       \
        const void *p = get(w, sizeof v);                                                 \
        if (p)                                                                            \
            memcpy(&v, p, sizeof v);                                                      \
        return v;                                                                         \
    }
WIRE_GETTER(get_u32, uint32_t)
WIRE_GETTER(get_i32, int32_t)
WIRE_GETTER(get_u64, uint64_t)
WIRE_GETTER(get_f64, double)

/* A str: points into the buffer (NUL-terminated), NULL when sent as NULL or malformed. */
static inline const char *get_str(Wire *w)
{
    uint32_t n = get_u32(w);
    const char *s;
    if (n == WIRE_NULL || w->bad)
        return NULL;
    s = get(w, (size_t)n + 1);
    if (s && s[n] != '\0') {
        w->bad = 1;
        return NULL;
    }
    return s;
}

/* ---- sending and receiving frames ----------------------------------------------------------- */

/* Send the frame in W whole; 0 done, -1 the peer is gone (no SIGPIPE: MSG_NOSIGNAL). */
static inline int wire_send(int fd, Wire *w)
{
    size_t done = 0;
    if (w->bad)
        return -1;
    while (done < w->len) {
        ssize_t n = send(fd, w->data + done, w->len - done, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return -1;
        done += (size_t)n;
    }
    return 0;
}

/* Receive one frame into W, a buffer used for receiving only: returns its kind, or 0 at end
 * of file or on an error; W's read position is then at the payload, and get_* stop at the
 * frame's end. recv asks for as much as the buffer holds, so a frame usually takes one
 * call; bytes of the next frame (a FRAME_LOG's successor) stay for the next wire_recv. */
static inline uint32_t wire_recv(int fd, Wire *w)
{
    uint32_t kind = 0, size;
    size_t need = 8;
    if (w->end && w->end < w->len) {
        memmove(w->data, w->data + w->end, w->len - w->end);
        w->len -= w->end;
    } else {
        w->len = 0;
    }
    w->end = w->pos = 0;
    w->bad = 0;
    for (;;) {
        ssize_t n;
        if (need == 8 && w->len >= 8) {
            memcpy(&kind, w->data, 4);
            memcpy(&size, w->data + 4, 4);
            need = 8 + (size_t)size;
        }
        if (w->len >= need)
            break;
        if (w->cap < need || w->cap < 4096) {
            size_t held = w->len, want = need > 4096 ? need : 4096;
            w->len = w->cap;
            if (!wire_room(w, want - w->cap))
                return 0;
            w->len = held;
        }
        n = recv(fd, w->data + w->len, w->cap - w->len, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return 0;
        w->len += (size_t)n;
    }
    w->end = need;
    w->pos = 8;
    return kind ? kind : (uint32_t)-1;
}

#endif
