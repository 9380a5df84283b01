/*
 * host_common.h - what host2.c and host3.c share: the step sizes, symbol
 * lookup in the dlopen'ed binary, and the status check.
 */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#define N_STEPS 1000
#define DT 1e-3
#define N_REPLAY 50

static void *lib;

/* The exported function `name` of the loaded binary; exits with 10 if missing. */
static void *sym(const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(10);
    }
    return p;
}

#define LOAD(T, name) T *name = (T *)sym(#name)

/* Returns `code` from the calling function unless `call` returns `ok`. */
#define CHECK_STATUS(status_type, ok, call, code)                                                \
    do {                                                                                         \
        status_type st_ = (call);                                                                \
        if (st_ != (ok)) {                                                                       \
            fprintf(stderr, "FAIL: %s returned %d\n", #call, (int)st_);                          \
            return code;                                                                         \
        }                                                                                        \
    } while (0)

#endif /* HOST_COMMON_H */
