/*
 * host2.c - minimal FMI 2.0 Co-Simulation host used by tests/test_fmus.py.
 *
 * usage: host2 <binary.so> <guid> <vr_tool_position> <vr_contact_force>
 *              <tool_position> <expected_force> <rel_tol>
 *
 * Loads the binary with dlopen, instantiates, initializes with a constant
 * tool_position, steps 1000 x 1 ms, compares contact_force with the expected
 * static value, then checks that a saved FMU state (direct and serialized)
 * reproduces the continued trajectory bit for bit, frees everything and
 * exits with 0 on success, non-zero on the first failure.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "host_common.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] status=%d %s: %s\n", name ? name : "?", (int)status,
            category ? category : "", message ? message : "");
}

#define CHECK(call, code) CHECK_STATUS(fmi2Status, fmi2OK, call, code)

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb;
    fmi2Component c;
    fmi2ValueReference vr_pos, vr_force;
    fmi2Real tool, expected, tol, force = 0.0, t = 0.0;
    fmi2FMUstate state = NULL, state2 = NULL;
    fmi2Real trace[N_REPLAY], replay[N_REPLAY];
    fmi2Byte *buf;
    size_t size = 0;
    int i;

    if (argc != 8) {
        fprintf(stderr, "usage: %s so guid vr_pos vr_force tool expected rel_tol\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    vr_pos = (fmi2ValueReference)strtoul(argv[3], NULL, 10);
    vr_force = (fmi2ValueReference)strtoul(argv[4], NULL, 10);
    tool = strtod(argv[5], NULL);
    expected = strtod(argv[6], NULL);
    tol = strtod(argv[7], NULL);

    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
        LOAD(fmi2TerminateTYPE, fmi2Terminate);
        LOAD(fmi2SetRealTYPE, fmi2SetReal);
        LOAD(fmi2GetRealTYPE, fmi2GetReal);
        LOAD(fmi2DoStepTYPE, fmi2DoStep);
        LOAD(fmi2GetFMUstateTYPE, fmi2GetFMUstate);
        LOAD(fmi2SetFMUstateTYPE, fmi2SetFMUstate);
        LOAD(fmi2FreeFMUstateTYPE, fmi2FreeFMUstate);
        LOAD(fmi2SerializedFMUstateSizeTYPE, fmi2SerializedFMUstateSize);
        LOAD(fmi2SerializeFMUstateTYPE, fmi2SerializeFMUstate);
        LOAD(fmi2DeSerializeFMUstateTYPE, fmi2DeSerializeFMUstate);

        memset(&cb, 0, sizeof cb);
        cb.logger = logger;
        cb.allocateMemory = calloc;
        cb.freeMemory = free;
        c = fmi2Instantiate("host2", fmi2CoSimulation, argv[2], "file:///tmp", &cb, fmi2False,
                            fmi2False);
        if (c == NULL) {
            fprintf(stderr, "FAIL: fmi2Instantiate returned NULL\n");
            return 4;
        }
        /* a step before initialization must be rejected */
        if (fmi2DoStep(c, 0.0, DT, fmi2True) != fmi2Error) {
            fprintf(stderr, "FAIL: fmi2DoStep before initialization was not rejected\n");
            return 5;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), 6);
        CHECK(fmi2EnterInitializationMode(c), 6);
        CHECK(fmi2SetReal(c, &vr_pos, 1, &tool), 6);
        CHECK(fmi2ExitInitializationMode(c), 6);
        for (i = 0; i < N_STEPS; i++) {
            CHECK(fmi2DoStep(c, t, DT, fmi2True), 7);
            t += DT;
        }
        CHECK(fmi2GetReal(c, &vr_force, 1, &force), 7);
        printf("contact_force = %.10g (expected %.10g)\n", force, expected);
        if (!(fabs(force - expected) <= tol * fabs(expected))) {
            fprintf(stderr, "FAIL: contact_force %.10g differs from %.10g by more than %g\n",
                    force, expected, tol);
            return 8;
        }

        /* state round trip: continue with a ramping tool, rewind, replay */
        CHECK(fmi2GetFMUstate(c, &state), 9);
        CHECK(fmi2SerializedFMUstateSize(c, state, &size), 9);
        buf = (fmi2Byte *)malloc(size);
        if (buf == NULL) {
            return 9;
        }
        CHECK(fmi2SerializeFMUstate(c, state, buf, size), 9);
        for (i = 0; i < N_REPLAY; i++) {
            fmi2Real x = tool * (1.0 + 0.01 * i);
            CHECK(fmi2SetReal(c, &vr_pos, 1, &x), 9);
            CHECK(fmi2DoStep(c, t + i * DT, DT, fmi2False), 9);
            CHECK(fmi2GetReal(c, &vr_force, 1, &trace[i]), 9);
        }
        for (int pass = 0; pass < 2; pass++) {
            if (pass == 0) {
                CHECK(fmi2SetFMUstate(c, state), 11);
            } else {
                CHECK(fmi2DeSerializeFMUstate(c, buf, size, &state2), 11);
                CHECK(fmi2SetFMUstate(c, state2), 11);
            }
            for (i = 0; i < N_REPLAY; i++) {
                fmi2Real x = tool * (1.0 + 0.01 * i);
                CHECK(fmi2SetReal(c, &vr_pos, 1, &x), 11);
                CHECK(fmi2DoStep(c, t + i * DT, DT, fmi2False), 11);
                CHECK(fmi2GetReal(c, &vr_force, 1, &replay[i]), 11);
            }
            if (memcmp(trace, replay, sizeof trace) != 0) {
                fprintf(stderr, "FAIL: replay %d after fmi2SetFMUstate differs\n", pass);
                return 12;
            }
        }
        printf("state round trip: %d steps replayed identically (direct and serialized)\n",
               N_REPLAY);
        free(buf);
        CHECK(fmi2FreeFMUstate(c, &state), 13);
        CHECK(fmi2FreeFMUstate(c, &state2), 13);
        if (state != NULL || state2 != NULL) {
            fprintf(stderr, "FAIL: fmi2FreeFMUstate did not clear the handle\n");
            return 13;
        }
        CHECK(fmi2Terminate(c), 14);
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    printf("OK\n");
    return 0;
}
