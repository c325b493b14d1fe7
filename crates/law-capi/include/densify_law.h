/* densify_law.h: the C ABI of densify's normal contact laws
 * (crates/law-capi/src/lib.rs; docs/design.md §12).
 *
 * Units mm, N, MPa. Approach h = r_i + r_j - d (h > 0 closed); a wall
 * contact is the mirror image, h = 2 delta with pair radius r_i. The S2 cap
 * is scaled, S2/(K2 R) <= cap, cap > 0; INFINITY means no cap.
 * Every function that returns int returns DENSIFY_OK or an error code;
 * constructors write a one-line message (file, field, value) into err.
 * Link: libdensify_law_capi.a -lpthread -ldl -lm. */
#ifndef DENSIFY_LAW_H
#define DENSIFY_LAW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DENSIFY_OK 0
#define DENSIFY_ERR_INPUT 1
#define DENSIFY_ERR_NULL 2
#define DENSIFY_ERR_PANIC 3
#define DENSIFY_ERR_UNRESOLVED 4

/* A law: Harthong (Eq. 10, incremental Eq. 6) or Storakers (Eq. 14). */
typedef struct DensifyLaw densify_law;

/* What a contact carries between updates. A new candidate is
 * densify_contact_new(): h = -INFINITY, force 0, open. */
typedef struct {
  double h;       /* approach of the last update (mm; < 0 open) */
  double force;   /* normal force of the whole contact (N) */
  double rho;     /* pair density of the last update */
  double rho0;    /* pair density at detection */
  int32_t closed; /* 1 closed, 0 open */
  int32_t reserved;
} densify_contact_state;

/* The outcome of one update. */
typedef struct {
  double stiffness; /* S = dF/dh used by the update (N/mm); 0 when open */
  int32_t capped;   /* 1 if the S2 cap applied */
  int32_t detected; /* 1 if the contact closed in this update */
} densify_update;

/* The Harthong law of a law.toml (as densify calibrate writes it) with
 * K2 (MPa) and the scaled S2 cap. */
int densify_law_from_file(const char *path, double k2, double cap, densify_law **out, char *err,
                          size_t err_len);
/* The Harthong law of coefficients (alpha1, beta1, gamma1, delta1, alpha2). */
int densify_law_harthong(const double coefficients[5], double k2, double cap, densify_law **out,
                         char *err, size_t err_len);
/* Storakers' law for K2 (MPa), n2 in [0, 1]. */
int densify_law_storakers(double k2, double n2, densify_law **out, char *err, size_t err_len);
void densify_law_free(densify_law *law);

densify_contact_state densify_contact_new(void);
/* Advance state to approach h at pair density rho, pair radius radius. */
int densify_law_update(const densify_law *law, double radius, double h, double rho,
                       densify_contact_state *state, densify_update *out);
/* Scaled Harthong stiffness S1/(K2R), S2/(K2R) at x = h/R, rho, rho0. */
int densify_law_stiffness(const densify_law *law, double x, double rho, double rho0, double *s1,
                          double *s2, int32_t *capped);
double densify_law_k2(const densify_law *law);
int32_t densify_law_needs_density(const densify_law *law);
/* E / (3 (1 - 2 nu)) / K2; NaN out of range. */
double densify_cap_bulk_modulus(double young, double poisson, double k2);
const char *densify_law_abi_version(void);

/* The volume (mm^3) of the radical Voronoi cell of a sphere of radius
 * radius: the box [lo, hi] relative to its centre (walls, or +-L/2 along a
 * periodic axis) clipped by the n candidates within range of the centre
 * (branch vectors branch[3k..3k+2] from the centre, radii[k] <= r_max,
 * tie keys keys[k], e.g. atom tags), given in any order. The result does
 * not depend on that order. DENSIFY_ERR_UNRESOLVED when a sphere beyond
 * range could still cut the cell (its largest vertex distance in *reach);
 * messages name the argument. */
int densify_radical_cell_volume(double radius, double r_max, double range, const double lo[3],
                                const double hi[3], size_t n, const double *branch,
                                const double *radii, const uint64_t *keys, double *volume,
                                double *reach, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif
