/* Drives the C ABI from C (crates/law-capi/tests/c_abi.rs compiles and runs
 * it): prints the struct layout, then one line per update read from stdin.
 *   abi_check LAW_TOML K2 CAP   (CAP "inf" for none)
 *   stdin: lines "radius h rho"
 *   stdout: "layout ..." then "state h force rho rho0 closed S capped detected"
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
