"""Gerris 2D Taylor-Culick sheet at the SPH test's parameters (quarter domain, symmetry planes
x = 0, y = 0): H = 0.1, half-length 12 H, rho_L 1, rho_G 1.2/998, mu_L = 1/1480.33,
mu_G = 0.018 mu_L, sigma = 1/30. Domain [0, 1.6] x [0, 0.4]: 4 boxes of 0.4.
Usage: mk.py N TEND_TAU > case.gfs"""
import math
import sys

N = int(sys.argv[1])
tend_tau = float(sys.argv[2])
level = round(math.log2(4 * N))
assert 2 ** level == 4 * N
tau = math.sqrt(0.1 ** 3 * 30)
print(f"""# Taylor-Culick sheet, {N} cells across H = 0.1 (level {level} in boxes of 0.4)
Define WE 30
Define RE 1480.331237
Define RHOG (1.2/998.)
Define MUR 0.018
Define VAR(T,min,max) (min + CLAMP(T,0,1)*(max - min))
Define RHO(T) VAR(T, RHOG, 1.)
Define MU(T) VAR(T, MUR/RE, 1./RE)
4 3 GfsSimulation GfsBox GfsGEdge {{ x = 0.5 y = 0.5 }} {{
  PhysicalParams {{ L = 0.4 }}
  Time {{ end = {tend_tau * tau:.6f} dtmax = 0.002 }}
  ApproxProjectionParams {{ tolerance = 1e-4 }}
  ProjectionParams {{ tolerance = 1e-4 }}
  Refine {level}
  VariableTracerVOF T
  VariableFiltered T1 T 1
  VariableCurvature K T Kmax
  SourceTension T (1./WE) K
  PhysicalParams {{ alpha = 1./RHO(T1) }}
  SourceViscosity MU(T1)
  InitFraction T (MIN(0.05 - y, 1.2 - x))
  Init {{}} {{ U = 0. V = 0. }}
  OutputTime {{ istep = 100 }} log
  OutputScalarSum {{ step = {tau / 10:.6f} }} volume {{ v = T }}
  OutputSimulation {{ step = {tau / 10:.6f} }} snap-%08.5f.txt {{ format = text variables = T,U,V }}
}}
GfsBox {{}}
GfsBox {{}}
GfsBox {{}}
GfsBox {{}}
1 2 right
2 3 right
3 4 right""")
