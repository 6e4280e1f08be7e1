# The benchmark model (docs/benchmarks.md section 1) with the thesis's own activation time constants
# (docs/model.md section 1: 10 ms / 40 ms); use it with muscle_model: thesis.
name: benchmark_thesis
base: benchmark_moco.yaml
activation: {tau_act: 0.010, tau_deact: 0.040}
