/* A plain C FMI 2.0 importer: dlopen the FMU's binary, run a fixed voltage
 * profile, print the final truth state. No Python anywhere in the process. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    (void)category;
    fprintf(stderr, "[%s:%d] %s\n", name, (int)status, message);
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: host BINARY GUID STEPS\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c) return 1;
    const fmi2ValueReference init_vr[] = {14, 15, 16};
    const fmi2Real init[] = {0.01, 0.005, 0.001};
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 1;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return 1;
    if (fmi2SetReal(c, init_vr, 3, init) != fmi2OK) return 1;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return 1;
    const fmi2ValueReference v_vr[] = {1, 2, 3};
    const fmi2Real volts[] = {1.0, -0.5, 0.25};
    long steps = atol(argv[3]);
    for (long k = 0; k < steps; k++) {
        if (fmi2SetReal(c, v_vr, 3, volts) != fmi2OK) return 1;
        if (fmi2DoStep(c, k * 0.1, 0.1, fmi2True) != fmi2OK) return 1;
    }
    const fmi2ValueReference out_vr[] = {100, 101, 102, 103, 104, 105, 106, 107, 108, 109};
    fmi2Real out[10];
    if (fmi2GetReal(c, out_vr, 10, out) != fmi2OK) return 1;
    for (int i = 0; i < 10; i++) printf("%.17g\n", out[i]);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    dlclose(lib);
    return 0;
}
