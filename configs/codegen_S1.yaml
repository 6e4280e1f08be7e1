# C code of subject S1's model, to use without Python:
#   nmsk codegen configs/codegen_S1.yaml
#   make -C build/c/S1 && build/c/S1/example
# writes build/c/S1/{nmsk_S1.c, nmsk_S1.h, libnmsk_S1.so, example.c, Makefile, manifest.json};
# manifest.json lists every function's inputs and outputs and the parameters p in order.
# Check the generated code against CasADi: nmsk codegen --check configs/codegen_S1.yaml
model:
  parameters: consistent        # a parameter set (consistent, thesis) or a model YAML, relative to this file
  subject: S1                   # thesis subject S1 (1.55 m, 46 kg), or a subject YAML; or give height and mass
  effects: []                   # e.g. [activation_dynamics]
functions: [muscle_torques, inverse_dynamics, ode_activation, energetics]
jacobians: true                 # also jac_nmsk_S1_<function>: exact Jacobians (CasADi AD)
directory: build/c/S1           # relative to the folder nmsk is run from
prefix: nmsk_S1                 # file names and C symbols: nmsk_S1_muscle_torques, ...
