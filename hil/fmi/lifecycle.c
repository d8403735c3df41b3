/* The call sequence's states and the live-instance table (lifecycle.h). A spin lock guards the table:
 * instances may live in several threads. */
#include "lifecycle.h"

#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>

static void *live[MAX_INSTANCES];
static atomic_flag table_lock = ATOMIC_FLAG_INIT;

static void lock_table(void) {
    while (atomic_flag_test_and_set_explicit(&table_lock, memory_order_acquire)) {
    }
}
static void unlock_table(void) { atomic_flag_clear_explicit(&table_lock, memory_order_release); }

/* Puts `to` in the first slot holding `from`; true if there was one. */
static bool swap(const void *from, void *to) {
    bool done = false;
    lock_table();
    for (int k = 0; k < MAX_INSTANCES && !done; k++)
        if (live[k] == from) {
            live[k] = to;
            done = true;
        }
    unlock_table();
    return done;
}

bool instance_register(void *instance) { return swap(NULL, instance); }

bool instance_forget(void *instance) { return swap(instance, NULL); }

bool instance_is_live(const void *instance) {
    bool found = false;
    lock_table();
    for (int k = 0; k < MAX_INSTANCES && !found; k++) found = live[k] == instance;
    unlock_table();
    return found;
}

void lifecycle_refuse(Lifecycle *life, const char *call, const char *fmt, ...) {
    char why[400], line[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof(why), fmt, ap);
    va_end(ap);
    snprintf(line, sizeof(line), "%s: %s", call, why);
    if (life->say) life->say(life, line);
}

bool lifecycle_allowed(void *instance, const char *call, int phases) {
    if (!instance || !instance_is_live(instance)) return false;
    Lifecycle *life = instance;
    if (life->phase & phases) return true;
    lifecycle_refuse(life, call, "illegal call sequence (not allowed in the current state)");
    life->phase = FAILED;
    return false;
}
