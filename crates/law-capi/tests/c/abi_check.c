/* Drives the C ABI from C (crates/law-capi/tests/c_abi.rs compiles and runs
 * it): prints the struct layout, then one line per update read from stdin.
 *   abi_check LAW_TOML K2 CAP   (CAP "inf" for none)
 *   stdin: lines "radius h rho"
 *   stdout: "layout ...", "version ...", "cell STATUS VOLUME" (the radical
 *           cell of a fixed polydisperse neighbourhood), then "state h force rho rho0 closed S capped detected"
 *           and "stiffness s1 s2 capped" (at x = h/radius, rho, rho0 = 0.6). */
#include "densify_law.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: abi_check LAW_TOML K2 CAP\n");
    return 2;
  }
  printf("layout %zu %zu %zu %zu %zu %zu %zu %zu %zu %zu\n", sizeof(densify_contact_state),
         offsetof(densify_contact_state, h), offsetof(densify_contact_state, force),
         offsetof(densify_contact_state, rho), offsetof(densify_contact_state, rho0),
         offsetof(densify_contact_state, closed), sizeof(densify_update),
         offsetof(densify_update, stiffness), offsetof(densify_update, capped),
         offsetof(densify_update, detected));
  printf("version %s\n", densify_law_abi_version());
  /* A sphere of radius 1 with eight neighbours of radii 0.8-1.2 near the
   * cube's corners and six on the axes (the Rust side has the same). */
  double branch[14 * 3], radii[14];
  uint64_t keys[14];
  for (int k = 0; k < 14; k++) {
    double d[3] = {0.0, 0.0, 0.0};
    if (k < 8) {
      for (int a = 0; a < 3; a++) d[a] = ((k >> a) & 1) ? 1.3 : -1.3 + 0.05 * a;
    } else {
      d[(k - 8) / 2] = ((k - 8) % 2) ? -2.1 : 1.9;
    }
    for (int a = 0; a < 3; a++) branch[3 * k + a] = d[a];
    radii[k] = 0.8 + 0.4 * (double) ((k * 5) % 14) / 13.0;
    keys[k] = (uint64_t) (100 - k);
  }
  double lo[3] = {-3.0, -3.0, -3.0}, hi[3] = {3.0, 3.0, 3.0}, volume = 0.0, reach = 0.0;
  char cell_err[256];
  int cell = densify_radical_cell_volume(1.0, 1.25, 5.0, lo, hi, 14, branch, radii, keys, &volume,
                                         &reach, cell_err, sizeof cell_err);
  printf("cell %d %.17g\n", cell, volume);
  char err[512];
  densify_law *law = NULL;
  double k2 = strtod(argv[2], NULL), cap = strtod(argv[3], NULL);
  int rc = densify_law_from_file(argv[1], k2, cap, &law, err, sizeof err);
  if (rc != DENSIFY_OK) {
    printf("error %d %s\n", rc, err);
    return 3;
  }
  densify_contact_state s = densify_contact_new();
  double r, h, rho;
  while (scanf("%lf %lf %lf", &r, &h, &rho) == 3) {
    densify_update u;
    rc = densify_law_update(law, r, h, rho, &s, &u);
    if (rc != DENSIFY_OK) {
      printf("update-error %d\n", rc);
      continue;
    }
    printf("state %.17g %.17g %.17g %.17g %d %.17g %d %d\n", s.h, s.force, s.rho, s.rho0, s.closed,
           u.stiffness, u.capped, u.detected);
    double s1, s2;
    int32_t capped;
    rc = densify_law_stiffness(law, h / r, rho, 0.6, &s1, &s2, &capped);
    printf("stiffness %d %.17g %.17g %d\n", rc, s1, s2, capped);
  }
  densify_law_free(law);
  return 0;
}
