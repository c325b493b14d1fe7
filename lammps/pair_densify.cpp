/* pair_style densify: densify's normal contact laws between spheres, with
 * the per-contact history of the incremental Harthong law (densify_lammps.h;
 * docs/design.md §12).
 *
 *   pair_style densify harthong FILE k2 K2 cap CAP|none|bulk E NU
 *   pair_style densify storakers k2 K2 n2 N2
 *   pair_coeff * *
 *
 * FILE is a law.toml as written by `densify calibrate`; K2 (MPa) is the
 * stress scale of the law, CAP the scaled S2 cap (S2/(K2 R) <= CAP), `bulk`
 * the DEM's default E/(3(1 - 2 nu))/K2. Needs fix densify/store.
 *
 * compute(), over a half neighbour list with newton off (a pair of two
 * owned atoms appears once; a pair with a ghost appears on both ranks):
 * 1. h = r_i + r_j - |x_i - x_j|, pair radius R = 2 r_i r_j/(r_i + r_j),
 *    pair density rho_ij = (rho_i + rho_j)/2 (Eq. 5), candidates within
 *    r_i + r_j + skin;
 * 2. i's entry for tag_j (a new open one when absent) is advanced by the
 *    Rust update (densify_law_update), the same call densify's DEM makes;
 *    when j is owned too its entry for tag_i receives the same state (each
 *    atom keeps a copy of each of its contacts, so histories migrate with
 *    atoms and a pair across ranks advances identically on both);
 * 3. the force F n, n = (x_i - x_j)/|x_i - x_j|, goes to the owned atoms
 *    only (no reverse communication);
 * 4. entries of partners no longer in the list are dropped.
 * single() reports the stored state of the pair for compute pair/local:
 * p1 tag_i, p2 tag_j, p3 h, p4 S, p5 F, p6 rho_ij, p7 rho0, p8 closed,
 * p9 the elastic energy F^2/(2 S) a closed contact would give back on
 * unloading at its stiffness S (0 when open), p10 capped (the S2 cap applied
 * in its last update). */
#include "densify_lammps.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "utils.h"

#include <cmath>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;

PairDensify::PairDensify(LAMMPS *lmp) : Pair(lmp), law(nullptr), store(nullptr), maxrad(0.0)
{
  single_enable = 1;
  single_extra = 10;
  svector = new double[single_extra];
  finitecutflag = 1;
  restartinfo = 0;
  no_virial_fdotr_compute = 1;
}

PairDensify::~PairDensify()
{
  densify_law_free(law);
  delete[] svector;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairDensify::allocate()
{
  allocated = 1;
  int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  memory->create(cutsq, n, n, "pair:cutsq");
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) setflag[i][j] = 0;
}

void PairDensify::settings(int narg, char **arg)
{
  if (narg < 1) error->all(FLERR, "pair_style densify: give harthong FILE ... or storakers ...");
  std::string kind = arg[0];
  double k2 = NAN, cap = NAN, n2 = NAN;
  std::string file;
  int a = 1;
  if (kind == "harthong") {
    if (narg < 2) error->all(FLERR, "pair_style densify harthong: missing the law.toml file");
    file = arg[a++];
  } else if (kind != "storakers") {
    error->all(FLERR, "pair_style densify: law {}: must be harthong or storakers", kind);
  }
  bool has_cap = false;
  while (a < narg) {
    std::string key = arg[a++];
    if (a >= narg) error->all(FLERR, "pair_style densify: keyword {} needs a value", key);
    if (key == "k2") {
      k2 = utils::numeric(FLERR, arg[a++], false, lmp);
    } else if (key == "n2") {
      n2 = utils::numeric(FLERR, arg[a++], false, lmp);
    } else if (key == "cap") {
      has_cap = true;
      std::string v = arg[a++];
      if (v == "none") {
        cap = INFINITY;
      } else if (v == "bulk") {
        if (a + 2 > narg) error->all(FLERR, "pair_style densify: cap bulk needs E and nu");
        double e = utils::numeric(FLERR, arg[a++], false, lmp);
        double nu = utils::numeric(FLERR, arg[a++], false, lmp);
        cap = std::isfinite(k2) ? densify_cap_bulk_modulus(e, nu, k2) : NAN;
        if (!std::isfinite(cap))
          error->all(FLERR, "pair_style densify: cap bulk E = {} nu = {} with k2 = {}: {}", e, nu,
                     k2, "needs k2 first, E > 0 and nu in (-1, 0.5)");
      } else {
        cap = utils::numeric(FLERR, v, false, lmp);
      }
    } else {
      error->all(FLERR, "pair_style densify: unknown keyword {}", key);
    }
  }
  if (!std::isfinite(k2)) error->all(FLERR, "pair_style densify {}: missing k2 VALUE", kind);
  char err[512];
  densify_law *made = nullptr;
  int rc;
  if (kind == "harthong") {
    if (!has_cap)
      error->all(FLERR, "pair_style densify harthong {}: missing cap VALUE|none|bulk E NU", file);
    rc = densify_law_from_file(file.c_str(), k2, cap, &made, err, sizeof err);
    law_text = fmt::format("harthong {} k2 {} cap {}", file, k2, cap);
  } else {
    if (std::isnan(n2)) error->all(FLERR, "pair_style densify storakers: missing n2 VALUE");
    rc = densify_law_storakers(k2, n2, &made, err, sizeof err);
    law_text = fmt::format("storakers k2 {} n2 {}", k2, n2);
  }
  if (rc != DENSIFY_OK) error->all(FLERR, "pair_style densify: {}", err);
  densify_law_free(law);
  law = made;
  if (comm->me == 0) utils::logmesg(lmp, "pair densify: {}\n", law_text);
}

void PairDensify::coeff(int narg, char **arg)
{
  if (narg != 2) error->all(FLERR, "pair_coeff for densify takes only the two types: * *");
  if (!allocated) allocate();
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) setflag[i][j] = 1;
}

void PairDensify::init_style()
{
  if (!atom->radius_flag) error->all(FLERR, "pair densify needs atom_style sphere (radii)");
  if (!law) error->all(FLERR, "pair densify: no law (pair_style densify ...)");
  auto fixes = modify->get_fix_by_style("^densify/store$");
  if (fixes.size() != 1)
    error->all(FLERR, "pair densify needs exactly one fix densify/store (found {})",
               fixes.size());
  store = dynamic_cast<FixDensifyStore *>(fixes[0]);
  neighbor->add_request(this, NeighConst::REQ_SIZE | NeighConst::REQ_NEWTON_OFF);
  double mine = 0.0;
  for (int i = 0; i < atom->nlocal; i++) mine = std::max(mine, atom->radius[i]);
  MPI_Allreduce(&mine, &maxrad, 1, MPI_DOUBLE, MPI_MAX, world);
}

double PairDensify::init_one(int, int)
{
  return 2.0 * maxrad;
}

void PairDensify::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  double **x = atom->x;
  double **f = atom->f;
  const double *radius = atom->radius;
  const tagint *tag = atom->tag;
  const double *rho = store->rho;
  const int nlocal = atom->nlocal, maxc = store->maxcontacts;
  touched.assign((size_t) nlocal * maxc, 0);
  // Find (or open) atom a's entry for partner p and mark it touched once.
  auto entry = [&](int a, tagint p) {
    int k = store->find(a, p);
    if (k < 0) k = store->add(a, p);
    char &t = touched[(size_t) a * maxc + k];
    if (t)
      error->one(FLERR,
                 "pair densify: atom {} meets atom {} twice (through two periodic images); "
                 "each periodic box length must exceed 2 (r_max + skin)",
                 tag[a], p);
    t = 1;
    return k;
  };
  for (int ii = 0; ii < list->inum; ii++) {
    int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    int jnum = list->numneigh[i];
    for (int jj = 0; jj < jnum; jj++) {
      int j = jlist[jj] & NEIGHMASK;
      double delx = x[i][0] - x[j][0];
      double dely = x[i][1] - x[j][1];
      double delz = x[i][2] - x[j][2];
      double dist = std::sqrt(delx * delx + dely * dely + delz * delz);
      double ri = radius[i], rj = radius[j];
      if (dist >= ri + rj + neighbor->skin) continue;
      if (tag[i] == tag[j])
        error->one(FLERR, "pair densify: atom {} touches its own periodic image", tag[i]);
      int k = entry(i, tag[j]);
      double h = ri + rj - dist;
      double pair_radius = 2.0 * ri * rj / (ri + rj);
      double rho_ij = 0.5 * (rho[i] + rho[j]);
      double *hist = &store->hist[i][k * HIST_N];
      densify_contact_state s = densify_state_of(hist);
      densify_update u;
      if (densify_law_update(law, pair_radius, h, rho_ij, &s, &u) != DENSIFY_OK)
        error->one(FLERR, "pair densify: atoms {} {}: bad contact h = {} R = {} rho = {}", tag[i],
                   tag[j], h, pair_radius, rho_ij);
      densify_store_state(hist, s, u);
      // A pair of two owned atoms is in the list once: j's copy is the same.
      if (j < nlocal) {
        int kj = entry(j, tag[i]);
        double *hj = &store->hist[j][kj * HIST_N];
        for (int v = 0; v < HIST_N; v++) hj[v] = hist[v];
      }
      if (!s.closed || s.force == 0.0) continue;
      double inv = 1.0 / dist;
      double fx = delx * inv * s.force, fy = dely * inv * s.force, fz = delz * inv * s.force;
      f[i][0] += fx;
      f[i][1] += fy;
      f[i][2] += fz;
      if (j < nlocal) {
        f[j][0] -= fx;
        f[j][1] -= fy;
        f[j][2] -= fz;
      }
      // newton off: a pair with a ghost tallies half here, half on its owner.
      if (evflag) ev_tally(i, j, nlocal, 0, 0.0, 0.0, s.force * inv, delx, dely, delz);
    }
  }
  for (int i = 0; i < nlocal; i++) {
    const tagint *p = store->partner[i];
    const char *t = &touched[(size_t) i * maxc];
    store->compact(i, [&](int k) { return p[k] < 0 || t[k]; });
  }
}

double PairDensify::single(int i, int j, int, int, double rsq, double, double, double &fforce)
{
  for (int v = 0; v < single_extra; v++) svector[v] = 0.0;
  svector[0] = (double) atom->tag[i];
  svector[1] = (double) atom->tag[j];
  fforce = 0.0;
  int k = store->find(i, atom->tag[j]);
  if (k < 0) return 0.0;
  const double *h = &store->hist[i][k * HIST_N];
  svector[2] = h[HIST_H];
  svector[3] = h[HIST_S];
  svector[4] = h[HIST_F];
  svector[5] = h[HIST_RHO];
  svector[6] = h[HIST_RHO0];
  svector[7] = h[HIST_CLOSED];
  bool closed = h[HIST_CLOSED] != 0.0 && h[HIST_S] > 0.0;
  svector[8] = closed ? 0.5 * h[HIST_F] * h[HIST_F] / h[HIST_S] : 0.0;
  svector[9] = closed ? h[HIST_CAPPED] : 0.0;
  fforce = h[HIST_F] / std::sqrt(rsq);
  return 0.0;
}
