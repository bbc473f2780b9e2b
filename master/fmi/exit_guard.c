/* A guard against an FMU that ends the master's process with exit() (some generated FMUs
 * do on a fatal error): C's exit runs the handlers registered with on_exit, not Python's
 * finalization, so a run that an FMU ended with exit(0) looked like a success (status 0,
 * nothing printed). While armed (an FMU loaded in the process), the handler writes the
 * message given to exit_guard_arm and ends the process with status 1 (or the FMU's own,
 * when not 0). Python's own exit disarms it first (an atexit callback of master.fmi.
 * exitguard: Python runs its atexit callbacks before C's exit handlers). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static volatile int armed;
static int registered;
static char text[2048];

static void when_exiting(int status, void *unused)
{
    char line[2200];
    int n;
    (void)unused;
    if (!armed)
        return;
    n = snprintf(line, sizeof line, "%s (exit status %d)\n", text, status);
    if (n > 0)
        (void)!write(2, line, (size_t)n < sizeof line ? (size_t)n : sizeof line - 1);
    _exit(status != 0 ? status : 1);
}

__attribute__((visibility("default"))) int exit_guard_arm(const char *message)
{
    strncpy(text, message, sizeof text - 1);
    text[sizeof text - 1] = '\0';
    if (!registered) {
        if (on_exit(when_exiting, NULL) != 0)
            return -1;
        registered = 1;
    }
    armed = 1;
    return 0;
}

__attribute__((visibility("default"))) void exit_guard_disarm(void)
{
    armed = 0;
}
