/*
 * host3.c - minimal FMI 3.0 Co-Simulation host used by tests/test_fmus.py.
 *
 * usage: host3 <binary.so> <instantiationToken> <vr_tool_position>
 *              <vr_contact_force> <tool_position> <expected_force> <rel_tol>
 *
 * Same checks as host2.c, through the FMI 3.0 API.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"
#include "host_common.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[host3] status=%d %s: %s\n", (int)status, category ? category : "",
            message ? message : "");
}

#define CHECK(call, code) CHECK_STATUS(fmi3Status, fmi3OK, call, code)

int main(int argc, char **argv) {
    fmi3Instance c;
    fmi3ValueReference vr_pos, vr_force;
    fmi3Float64 tool, expected, tol, force = 0.0, t = 0.0, last = 0.0;
    fmi3FMUState state = NULL, state2 = NULL;
    fmi3Float64 trace[N_REPLAY], replay[N_REPLAY];
    fmi3Byte *buf;
    fmi3Boolean event, term, early;
    size_t size = 0;
    int i;

    if (argc != 8) {
        fprintf(stderr, "usage: %s so token vr_pos vr_force tool expected rel_tol\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    vr_pos = (fmi3ValueReference)strtoul(argv[3], NULL, 10);
    vr_force = (fmi3ValueReference)strtoul(argv[4], NULL, 10);
    tool = strtod(argv[5], NULL);
    expected = strtod(argv[6], NULL);
    tol = strtod(argv[7], NULL);

    {
        LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
        LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);
        LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode);
        LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode);
        LOAD(fmi3TerminateTYPE, fmi3Terminate);
        LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64);
        LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64);
        LOAD(fmi3DoStepTYPE, fmi3DoStep);
        LOAD(fmi3GetFMUStateTYPE, fmi3GetFMUState);
        LOAD(fmi3SetFMUStateTYPE, fmi3SetFMUState);
        LOAD(fmi3FreeFMUStateTYPE, fmi3FreeFMUState);
        LOAD(fmi3SerializedFMUStateSizeTYPE, fmi3SerializedFMUStateSize);
        LOAD(fmi3SerializeFMUStateTYPE, fmi3SerializeFMUState);
        LOAD(fmi3DeserializeFMUStateTYPE, fmi3DeserializeFMUState);

        c = fmi3InstantiateCoSimulation("host3", argv[2], "/tmp/", fmi3False, fmi3False,
                                        fmi3False, fmi3False, NULL, 0, NULL, logger, NULL);
        if (c == NULL) {
            fprintf(stderr, "FAIL: fmi3InstantiateCoSimulation returned NULL\n");
            return 4;
        }
        if (fmi3DoStep(c, 0.0, DT, fmi3True, &event, &term, &early, &last) != fmi3Error) {
            fprintf(stderr, "FAIL: fmi3DoStep before initialization was not rejected\n");
            return 5;
        }
        CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), 6);
        CHECK(fmi3SetFloat64(c, &vr_pos, 1, &tool, 1), 6);
        CHECK(fmi3ExitInitializationMode(c), 6);
        for (i = 0; i < N_STEPS; i++) {
            CHECK(fmi3DoStep(c, t, DT, fmi3True, &event, &term, &early, &last), 7);
            if (event || term || early || fabs(last - (t + DT)) > 1e-12) {
                fprintf(stderr, "FAIL: unexpected fmi3DoStep flags or lastSuccessfulTime\n");
                return 7;
            }
            t += DT;
        }
        CHECK(fmi3GetFloat64(c, &vr_force, 1, &force, 1), 7);
        printf("contact_force = %.10g (expected %.10g)\n", force, expected);
        if (!(fabs(force - expected) <= tol * fabs(expected))) {
            fprintf(stderr, "FAIL: contact_force %.10g differs from %.10g by more than %g\n",
                    force, expected, tol);
            return 8;
        }

        CHECK(fmi3GetFMUState(c, &state), 9);
        CHECK(fmi3SerializedFMUStateSize(c, state, &size), 9);
        buf = (fmi3Byte *)malloc(size);
        if (buf == NULL) {
            return 9;
        }
        CHECK(fmi3SerializeFMUState(c, state, buf, size), 9);
        for (i = 0; i < N_REPLAY; i++) {
            fmi3Float64 x = tool * (1.0 + 0.01 * i);
            CHECK(fmi3SetFloat64(c, &vr_pos, 1, &x, 1), 9);
            CHECK(fmi3DoStep(c, t + i * DT, DT, fmi3False, &event, &term, &early, &last), 9);
            CHECK(fmi3GetFloat64(c, &vr_force, 1, &trace[i], 1), 9);
        }
        for (int pass = 0; pass < 2; pass++) {
            if (pass == 0) {
                CHECK(fmi3SetFMUState(c, state), 11);
            } else {
                CHECK(fmi3DeserializeFMUState(c, buf, size, &state2), 11);
                CHECK(fmi3SetFMUState(c, state2), 11);
            }
            for (i = 0; i < N_REPLAY; i++) {
                fmi3Float64 x = tool * (1.0 + 0.01 * i);
                CHECK(fmi3SetFloat64(c, &vr_pos, 1, &x, 1), 11);
                CHECK(fmi3DoStep(c, t + i * DT, DT, fmi3False, &event, &term, &early, &last), 11);
                CHECK(fmi3GetFloat64(c, &vr_force, 1, &replay[i], 1), 11);
            }
            if (memcmp(trace, replay, sizeof trace) != 0) {
                fprintf(stderr, "FAIL: replay %d after fmi3SetFMUState differs\n", pass);
                return 12;
            }
        }
        printf("state round trip: %d steps replayed identically (direct and serialized)\n",
               N_REPLAY);
        free(buf);
        CHECK(fmi3FreeFMUState(c, &state), 13);
        CHECK(fmi3FreeFMUState(c, &state2), 13);
        if (state != NULL || state2 != NULL) {
            fprintf(stderr, "FAIL: fmi3FreeFMUState did not clear the handle\n");
            return 13;
        }
        CHECK(fmi3Terminate(c), 14);
        fmi3FreeInstance(c);
    }
    dlclose(lib);
    printf("OK\n");
    return 0;
}
