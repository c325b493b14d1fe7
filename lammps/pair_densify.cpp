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
 *    when j is owned too, its entry for tag_i is advanced by the same call
 *    (each atom keeps and advances its own copy of each of its contacts,
 *    so histories migrate with atoms and a pair advances the same way on
 *    one rank as across two);
 * 3. the force F n, n = (x_i - x_j)/|x_i - x_j|, is kept with the owned
 *    atoms' entries (no reverse communication);
 * 4. each owned atom adds its entries' forces in the order of the partners'
 *    tags, so that its force has the same bits whatever the neighbour
 *    list's order, i.e. on any number of ranks (with the cells of fix
 *    densify/store's `cells`, a run then has the same bits on 1 and 2
 *    ranks);
 * 5. entries of partners no longer in the list are dropped.
 * In the first setup after a restart (FixDensifyStore::holding()) steps 2
 * and 5 are skipped: each closed contact's stored force is applied as it
 * is, the force the uninterrupted run holds at this step.
 * single() reports the stored state of the pair for compute pair/local:
 * p1 tag_i, p2 tag_j, p3 h, p4 S, p5 F, p6 rho_ij, p7 rho0, p8 closed,
 * p9 the elastic energy F^2/(2 S) a closed contact would give back on
 * unloading at its stiffness S (0 when open), p10 capped (the S2 cap applied
 * in its last update).
 *
 * Restart files: the histories are per-atom data of fix densify/store; the
 * pair style writes (restartinfo) only which law and which store fix ID made
 * them, not the law itself. After read_restart the user re-issues
 * pair_style, pair_coeff and the store fix (same ID); init_style() then
 * refuses a store that was not restored from the file, or a law whose
 * fingerprint (its responses to a fixed sequence of updates) differs. */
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

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;

PairDensify::PairDensify(LAMMPS *lmp) :
    Pair(lmp), law(nullptr), store(nullptr), maxrad(0.0), from_restart(false)
{
  single_enable = 1;
  single_extra = 10;
  svector = new double[single_extra];
  finitecutflag = 1;
  restartinfo = 1;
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
  if (!law)
    error->all(FLERR, "pair densify: no law: {}",
               from_restart ? "a restart file does not carry it; re-issue pair_style densify ... "
                              "and pair_coeff * * after read_restart"
                            : "pair_style densify ...");
  auto fixes = modify->get_fix_by_style("^densify/store$");
  if (fixes.size() != 1)
    error->all(FLERR, "pair densify needs exactly one fix densify/store (found {})",
               fixes.size());
  store = dynamic_cast<FixDensifyStore *>(fixes[0]);
  if (from_restart) {
    from_restart = false;
    int any = 0;
    MPI_Allreduce(&store->restored, &any, 1, MPI_INT, MPI_MAX, world);
    if (!any)
      error->all(FLERR,
                 "pair densify: the restart file holds the contact histories of fix {} "
                 "densify/store, but fix {} did not receive them (another ID, or defined after "
                 "a run): define `fix {} GROUP densify/store ...` after read_restart",
                 restart_store_id, store->id, restart_store_id);
    if (!restart_fingerprint.empty() && fingerprint() != restart_fingerprint)
      error->all(FLERR,
                 "pair densify: the restart file's contact histories were made by the law "
                 "`{}`, but pair_style densify now gives `{}`, another law; re-issue the "
                 "pair_style of the run that wrote the restart",
                 restart_law_text, law_text);
  }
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
  const bool hold = store->holding();
  touched.assign((size_t) nlocal * maxc, 0);
  // Step 3: the force of each owned atom's entry k (and whether it has one).
  entry_force.assign((size_t) nlocal * maxc * 3, 0.0);
  has_force.assign((size_t) nlocal * maxc, 0);
  auto keep_force = [&](int a, int k, double fx, double fy, double fz) {
    double *e = &entry_force[((size_t) a * maxc + k) * 3];
    e[0] = fx;
    e[1] = fy;
    e[2] = fz;
    has_force[(size_t) a * maxc + k] = 1;
  };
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
      double h = ri + rj - dist;
      double pair_radius = 2.0 * ri * rj / (ri + rj);
      double rho_ij = 0.5 * (rho[i] + rho[j]);
      double inv = 1.0 / dist;
      // Steps 2-3 for owned atom a's entry of partner b, its branch vector
      // sign * (x_i - x_j); the contact's force on a (0 when open).
      auto side = [&](int a, int b, double sign) {
        double force;
        int k;
        if (hold) {
          // The first setup after a restart: the restart's state as it is.
          k = store->find(a, tag[b]);
          if (k < 0) return 0.0;
          const double *hist = &store->hist[a][k * HIST_N];
          if (hist[HIST_CLOSED] == 0.0) return 0.0;
          force = hist[HIST_F];
        } else {
          k = entry(a, tag[b]);
          double *hist = &store->hist[a][k * HIST_N];
          densify_contact_state s = densify_state_of(hist);
          densify_update u;
          if (densify_law_update(law, pair_radius, h, rho_ij, &s, &u) != DENSIFY_OK)
            error->one(FLERR, "pair densify: atoms {} {}: bad contact h = {} R = {} rho = {}",
                       tag[a], tag[b], h, pair_radius, rho_ij);
          densify_store_state(hist, s, u);
          if (!s.closed) return 0.0;
          force = s.force;
        }
        if (force != 0.0) {
          double c = sign * inv * force;
          keep_force(a, k, delx * c, dely * c, delz * c);
        }
        return force;
      };
      double force = side(i, j, 1.0);
      // A pair of two owned atoms is in the list once: j advances its own
      // entry too (the same bits as i's while their histories agree; a pair
      // across a periodic boundary, met through images on both sides, has
      // two entries that may differ in their last bits).
      if (j < nlocal) side(j, i, -1.0);
      // newton off: a pair with a ghost tallies half here, half on its owner.
      if (evflag && force != 0.0)
        ev_tally(i, j, nlocal, 0, 0.0, 0.0, force * inv, delx, dely, delz);
    }
  }
  // Step 4: each owned atom's forces in the order of its partners' tags.
  std::vector<int> order;
  for (int i = 0; i < nlocal; i++) {
    const tagint *p = store->partner[i];
    order.clear();
    for (int k = 0; k < store->npartner[i]; k++)
      if (has_force[(size_t) i * maxc + k]) order.push_back(k);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return p[a] < p[b]; });
    for (int k : order) {
      const double *e = &entry_force[((size_t) i * maxc + k) * 3];
      f[i][0] += e[0];
      f[i][1] += e[1];
      f[i][2] += e[2];
    }
  }
  if (hold) return;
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

std::vector<double> PairDensify::fingerprint() const
{
  std::vector<double> out;
  if (!law) return out;
  out.push_back(densify_law_k2(law));
  out.push_back(densify_law_needs_density(law));
  // An open candidate, its detection, loading into S2 and the cap, unloading.
  const double probes[][2] = {{-0.01, 0.5}, {0.01, 0.55}, {0.05, 0.65}, {0.15, 0.8},
                              {0.3, 0.95},  {0.45, 0.99}, {0.1, 0.9}};
  densify_contact_state s = densify_contact_new();
  for (const auto &p : probes) {
    densify_update u = {0.0, 0, 0};
    if (densify_law_update(law, 1.0, p[0], p[1], &s, &u) != DENSIFY_OK) out.push_back(-1.0);
    out.push_back(s.force);
    out.push_back(u.stiffness);
    out.push_back(u.capped);
  }
  return out;
}

/* The restart record (proc 0 writes, every rank reads): four ints (format
 * 35, version 1, HIST_N, the fingerprint's length), the fingerprint, the law
 * text and the store fix ID (each an int length and its characters). */
void PairDensify::write_restart(FILE *fp)
{
  std::vector<double> fpr = fingerprint();
  std::string sid;
  if (store) sid = store->id;
  else {
    auto fixes = modify->get_fix_by_style("^densify/store$");
    if (fixes.size() == 1) sid = fixes[0]->id;
  }
  int head[4] = {35, 1, HIST_N, (int) fpr.size()};
  fwrite(head, sizeof(int), 4, fp);
  fwrite(fpr.data(), sizeof(double), fpr.size(), fp);
  for (const std::string *t : {&law_text, &sid}) {
    int n = (int) t->size();
    fwrite(&n, sizeof(int), 1, fp);
    fwrite(t->data(), 1, n, fp);
  }
}

void PairDensify::read_restart(FILE *fp)
{
  int head[4] = {0, 0, 0, 0};
  if (comm->me == 0) utils::sfread(FLERR, head, sizeof(int), 4, fp, nullptr, error);
  MPI_Bcast(head, 4, MPI_INT, 0, world);
  if (head[0] != 35 || head[1] != 1 || head[2] != HIST_N || head[3] < 0 || head[3] > 1000)
    error->all(FLERR,
               "pair densify: the restart file's pair record (format {} version {}, {} values "
               "per contact) is not this plugin's (35, 1, {})",
               head[0], head[1], head[2], (int) HIST_N);
  restart_fingerprint.assign(head[3], 0.0);
  if (comm->me == 0 && head[3] > 0)
    utils::sfread(FLERR, restart_fingerprint.data(), sizeof(double), head[3], fp, nullptr, error);
  if (head[3] > 0) MPI_Bcast(restart_fingerprint.data(), head[3], MPI_DOUBLE, 0, world);
  for (std::string *t : {&restart_law_text, &restart_store_id}) {
    int n = 0;
    if (comm->me == 0) utils::sfread(FLERR, &n, sizeof(int), 1, fp, nullptr, error);
    MPI_Bcast(&n, 1, MPI_INT, 0, world);
    std::vector<char> c(n > 0 ? n : 1);
    if (comm->me == 0 && n > 0) utils::sfread(FLERR, c.data(), 1, n, fp, nullptr, error);
    if (n > 0) MPI_Bcast(c.data(), n, MPI_CHAR, 0, world);
    t->assign(c.data(), n > 0 ? n : 0);
  }
  from_restart = !restart_store_id.empty();
}
