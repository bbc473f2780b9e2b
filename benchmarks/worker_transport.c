/* The round trip of the worker's transport, alone (docs/design.md, "The worker process"):
 * a parent and a child process exchange a 64-byte request and a 64-byte reply, ROUNDS
 * times, over
 *
 *   socket  a SOCK_STREAM socketpair, blocking send/recv (what fmi2_worker.h uses);
 *   futex   shared memory, a sequence number per direction, FUTEX_WAIT/FUTEX_WAKE;
 *   spin    shared memory, each side spinning up to SPIN polls before it sleeps on the futex.
 *
 *   cc -O2 -o /tmp/worker_transport benchmarks/worker_transport.c && /tmp/worker_transport
 *
 * prints the microseconds per round trip of each, best of 5 rounds of ROUNDS.
 */
#define _GNU_SOURCE
#include <linux/futex.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define ROUNDS 20000
#define SPIN 2000

typedef struct {
    _Atomic uint32_t seq[2]; /* [0] requests sent, [1] replies sent */
    char data[2][64];
} Shared;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

static void futex(_Atomic uint32_t *at, int op, uint32_t value)
{
    syscall(SYS_futex, at, op, value, NULL, NULL, 0);
}

/* wait until seq[which] != old (spinning first up to SPIN polls if spin) */
static void await_change(Shared *s, int which, uint32_t old, int spin)
{
    for (int i = 0; spin && i < SPIN; ++i)
        if (atomic_load_explicit(&s->seq[which], memory_order_acquire) != old)
            return;
    while (atomic_load_explicit(&s->seq[which], memory_order_acquire) == old)
        futex(&s->seq[which], FUTEX_WAIT, old);
}

static void post(Shared *s, int which)
{
    atomic_fetch_add_explicit(&s->seq[which], 1, memory_order_release);
    futex(&s->seq[which], FUTEX_WAKE, 1);
}

static double run_shared(int spin)
{
    Shared *s = mmap(NULL, sizeof *s, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS,
                     -1, 0);
    double t0, t;
    memset(s, 0, sizeof *s);
    pid_t pid = fork();
    if (pid == 0) {
        for (uint32_t k = 0; k < ROUNDS; ++k) {
            await_change(s, 0, k, spin);
            memcpy(s->data[1], s->data[0], 64);
            post(s, 1);
        }
        _exit(0);
    }
    t0 = now();
    for (uint32_t k = 0; k < ROUNDS; ++k) {
        memset(s->data[0], (int)k, 64);
        post(s, 0);
        await_change(s, 1, k, spin);
    }
    t = now() - t0;
    waitpid(pid, NULL, 0);
    munmap(s, sizeof *s);
    return t / ROUNDS * 1e6;
}

static double run_socket(void)
{
    int sv[2];
    char buf[64];
    double t0, t;
    socketpair(AF_UNIX, SOCK_STREAM, 0, sv);
    pid_t pid = fork();
    if (pid == 0) {
        close(sv[0]);
        for (int k = 0; k < ROUNDS; ++k) {
            if (recv(sv[1], buf, sizeof buf, MSG_WAITALL) != sizeof buf)
                _exit(1);
            send(sv[1], buf, sizeof buf, 0);
        }
        _exit(0);
    }
    close(sv[1]);
    memset(buf, 1, sizeof buf);
    t0 = now();
    for (int k = 0; k < ROUNDS; ++k) {
        send(sv[0], buf, sizeof buf, 0);
        recv(sv[0], buf, sizeof buf, MSG_WAITALL);
    }
    t = now() - t0;
    close(sv[0]);
    waitpid(pid, NULL, 0);
    return t / ROUNDS * 1e6;
}

int main(void)
{
    const char *names[] = {"socket", "futex", "spin"};
    for (int mode = 0; mode < 3; ++mode) {
        double best = 1e9;
        for (int r = 0; r < 5; ++r) {
            double us = mode == 0 ? run_socket() : run_shared(mode == 2);
            if (us < best)
                best = us;
        }
        printf("%-6s %6.2f us per round trip\n", names[mode], best);
    }
    return 0;
}
