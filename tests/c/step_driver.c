/* Runs the generated step over records read from stdin; for the sanitizer tests.
 *
 * Input: binary doubles, per record y[12], r[12], xi[N_STATE], p[N_PARAMS].
 * Output: binary doubles, per record out[N_OUTPUT], xi_next[N_STATE], status.
 * Every struct of the generated header is an array of reals (checked there).
 */
#include <stdio.h>
#include <string.h>

#include "vdva.h"

static int read_reals(vdva_real *dst, size_t n) {
  double v;
  size_t i;
  for (i = 0; i < n; ++i) {
    if (fread(&v, sizeof v, 1, stdin) != 1) return 0;
    dst[i] = (vdva_real)v;
  }
  return 1;
}

static void write_reals(const vdva_real *src, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) {
    double v = (double)src[i];
    fwrite(&v, sizeof v, 1, stdout);
  }
}

int main(void) {
  vdva_params p;
  vdva_state s;
  vdva_measurement m;
  vdva_setpoint sp;
  vdva_output o;
  vdva_real buf[12];
  long count = 0;
  vdva_init(&p, &s);
  for (;;) {
    double status;
    if (!read_reals(buf, 12)) break;
    memcpy(&m, buf, sizeof m);
    if (!read_reals(buf, 12)) break;
    memcpy(&sp, buf, sizeof sp);
    if (VDVA_N_STATE > 0 && !read_reals((vdva_real *)(void *)&s, VDVA_N_STATE)) break;
    if (!read_reals((vdva_real *)(void *)&p, VDVA_N_PARAMS)) break;
    status = (double)vdva_step(&p, &s, &m, &sp, &o);
    write_reals((const vdva_real *)(const void *)&o, VDVA_N_OUTPUT);
    write_reals((const vdva_real *)(const void *)&s, VDVA_N_STATE);
    fwrite(&status, sizeof status, 1, stdout);
    ++count;
  }
  fprintf(stderr, "step_driver: %ld records\n", count);
  return 0;
}
