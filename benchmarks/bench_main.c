/* bench_main.c: calls one controller step implementation N times (for callgrind).
 * usage: bench_main gen|hand N   -- the generated vdva_step or the hand-written hand_step.
 * Inputs cycle through a few near-hover states (the nominal path, no guard active).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vdva.h"

uint32_t hand_step(const vdva_params *params, vdva_state *state, const vdva_measurement *meas,
                   const vdva_setpoint *setp, vdva_output *out);

typedef uint32_t (*step_fn)(const vdva_params *, vdva_state *, const vdva_measurement *,
                            const vdva_setpoint *, vdva_output *);

int main(int argc, char **argv) {
  vdva_params p;
  vdva_state s;
  vdva_measurement m;
  vdva_setpoint r;
  vdva_output o;
  step_fn step;
  long n, k;
  uint32_t acc = 0;
  double sum = 0;
  if (argc != 3) return 2;
  step = strcmp(argv[1], "hand") == 0 ? hand_step : vdva_step;
  n = atol(argv[2]);
  vdva_init(&p, &s);
  memset(&m, 0, sizeof m);
  memset(&r, 0, sizeof r);
  for (k = 0; k < n; ++k) {
    m.x = (vdva_real)(1e-4 * (double)(k % 7));
    m.phi = (vdva_real)(1e-5 * (double)(k % 5));
    m.dz = (vdva_real)(-1e-4 * (double)(k % 3));
    acc |= step(&p, &s, &m, &r, &o);
    sum += (double)o.u + (double)o.tau_theta;
  }
  printf("%s: %ld steps, status %lu, checksum %.17g\n", argv[1], n, (unsigned long)acc, sum);
  return 0;
}
