/* fix densify/store: per-atom densities and contact histories of the
 * densify pair style and walls (densify_lammps.h; docs/design.md §12).
 *
 *   fix ID group densify/store [maxcontacts N] [rho R] [state FILE]
 *                              [cells every N | voronoi COMPUTE_ID every N]
 *
 * 1. Every atom carries rho (default R = 0) and a list of at most N contacts
 *    (default 32); the lists migrate with their atoms (pack/unpack_exchange).
 * 2. With `state FILE`, the densities and contact histories of a densify
 *    state (`densify-lammps-state 1`, written by densify_dem::lammps) are
 *    loaded onto the owning ranks; each contact goes to both of its atoms.
 * 3. Before the force computation of every N-th step (and at setup)
 *    rho_i = (4/3) pi r_i^3 / V_i, with V_i atom i's radical cell:
 *    - `cells`: densify's own cell (densify_radical_cell_volume, the DEM's
 *      per-sphere cell, crates/law/src/radical_cell.rs): the box (walls on
 *      the non-periodic axes, -+L/2 on the periodic ones) clipped by every
 *      atom and image within the ghost cutoff (comm_modify cutoff), found
 *      by binning the owned and ghost atoms, those within 3.5 r_max first;
 *      the cells then do not depend on the decomposition (the same bits on
 *      1 and 2 ranks);
 *    - `voronoi`: the first column of the given compute (compute
 *      voronoi/atom with the radius option), voro++'s cells, which differ
 *      between decompositions in their last bits.
 * 4. Before every force computation rho is forwarded to the ghost atoms.
 * 5. write_restart stores each atom's rho and contact list with the atom
 *    (pack_restart: the LAMMPS per-atom restart of a fix); after
 *    read_restart, re-defining this fix with the same ID restores them
 *    (unpack_restart); the first setup after it keeps the restart's rho and
 *    contact states (hold_setup: no cells, no contact update), so that the
 *    run goes on as the uninterrupted one.
 * The fix's per-atom vector is rho (dump custom ... f_ID). */
#include "densify_lammps.h"

#include "atom.h"
#include "comm.h"
#include "compute.h"
#include "domain.h"
#include "error.h"
#include "memory.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <vector>

using namespace LAMMPS_NS;
using namespace FixConst;

densify_contact_state LAMMPS_NS::densify_state_of(const double *h)
{
  densify_contact_state s;
  s.h = h[HIST_H];
  s.force = h[HIST_F];
  s.rho = h[HIST_RHO];
  s.rho0 = h[HIST_RHO0];
  s.closed = h[HIST_CLOSED] != 0.0 ? 1 : 0;
  s.reserved = 0;
  return s;
}

void LAMMPS_NS::densify_store_state(double *h, const densify_contact_state &s,
                                    const densify_update &u)
{
  h[HIST_H] = s.h;
  h[HIST_F] = s.force;
  h[HIST_RHO] = s.rho;
  h[HIST_RHO0] = s.rho0;
  h[HIST_CLOSED] = s.closed ? 1.0 : 0.0;
  h[HIST_S] = u.stiffness;
  h[HIST_CAPPED] = u.capped ? 1.0 : 0.0;
}

FixDensifyStore::FixDensifyStore(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), maxcontacts(32), rho(nullptr), npartner(nullptr), partner(nullptr),
    hist(nullptr), restored(0), hold_setup(0), f_restart(nullptr), rho_default(0.0), voronoi_every(1),
    cells_every(0), cells_rmax(0.0), restart_checked(0)
{
  if (!atom->radius_flag) error->all(FLERR, "fix densify/store needs atom_style sphere (radii)");
  std::string state;
  for (int a = 3; a < narg; a++) {
    std::string key = arg[a];
    auto value = [&](const char *what) -> const char * {
      if (a + 1 >= narg) error->all(FLERR, "fix densify/store: keyword {} needs {}", key, what);
      return arg[++a];
    };
    if (key == "maxcontacts") {
      maxcontacts = utils::inumeric(FLERR, value("a count"), false, lmp);
      if (maxcontacts < 1)
        error->all(FLERR, "fix densify/store: maxcontacts = {}: must be at least 1", maxcontacts);
    } else if (key == "rho") {
      rho_default = utils::numeric(FLERR, value("a density"), false, lmp);
    } else if (key == "state") {
      state = value("a file");
    } else if (key == "cells") {
      if (a + 2 >= narg || std::string(arg[a + 1]) != "every")
        error->all(FLERR, "fix densify/store: cells must be followed by every N");
      a++;
      cells_every = utils::inumeric(FLERR, arg[++a], false, lmp);
      if (cells_every < 1)
        error->all(FLERR, "fix densify/store: cells every = {}: must be at least 1", cells_every);
    } else if (key == "voronoi") {
      voronoi_id = value("a compute ID");
      if (a + 2 >= narg || std::string(arg[a + 1]) != "every")
        error->all(FLERR, "fix densify/store: voronoi {} must be followed by every N", voronoi_id);
      a++;
      voronoi_every = utils::inumeric(FLERR, arg[++a], false, lmp);
      if (voronoi_every < 1)
        error->all(FLERR, "fix densify/store: voronoi every = {}: must be at least 1",
                   voronoi_every);
    } else {
      error->all(FLERR, "fix densify/store: unknown keyword {}", key);
    }
  }
  if (cells_every && !voronoi_id.empty())
    error->all(FLERR, "fix densify/store: cells and voronoi {}: give one source of cells",
               voronoi_id);
  comm_forward = 1;
  peratom_flag = 1;
  size_peratom_cols = 0;
  peratom_freq = 1;
  maxexchange = 8 + maxcontacts * (1 + HIST_N);
  restart_peratom = 1;
  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
  state_file = state;
  if (!state.empty()) read_state(state);
}

FixDensifyStore::~FixDensifyStore()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(rho);
  memory->destroy(npartner);
  memory->destroy(partner);
  memory->destroy(hist);
  memory->destroy(f_restart);
}

int FixDensifyStore::setmask()
{
  return PRE_FORCE | INITIAL_INTEGRATE;
}

void FixDensifyStore::init()
{
  if (!restart_checked) {
    restart_checked = 1;
    int any = 0;
    MPI_Allreduce(&restored, &any, 1, MPI_INT, MPI_MAX, world);
    if (any && !state_file.empty())
      error->all(FLERR,
                 "fix {} densify/store: its contact histories come from the restart file and "
                 "from state {}; drop the state keyword to continue the restart",
                 id, state_file);
    hold_setup = any;
    if (any) {
      // The restart's forces must be in place before the integrator uses them.
      for (Fix *f : modify->get_fix_list()) {
        if (f == this) break;
        if (f->time_integrate)
          error->all(FLERR,
                     "fix {} densify/store: define it before the time integration fix {} ({}) "
                     "so that the restart's forces are integrated at the first step",
                     id, f->id, f->style);
      }
    }
  }
  if (cells_every) {
    if (domain->triclinic)
      error->all(FLERR, "fix densify/store: cells: the box must be orthogonal (not triclinic)");
    return;
  }
  if (voronoi_id.empty()) return;
  Compute *c = modify->get_compute_by_id(voronoi_id);
  if (!c) error->all(FLERR, "fix densify/store: no compute with ID {}", voronoi_id);
  if (!c->peratom_flag || c->size_peratom_cols < 1)
    error->all(FLERR, "fix densify/store: compute {} gives no per-atom array of cell volumes",
               voronoi_id);
  // A radical cell is exact only when all its neighbours are ghosts; with
  // the default ghost cutoff (pair cutoff + skin) cells near sub-domain and
  // periodic boundaries were off by up to 4e-3 (docs/design.md §12).
  double mine = 0.0;
  for (int i = 0; i < atom->nlocal; i++) mine = std::max(mine, atom->radius[i]);
  double rmax = 0.0;
  MPI_Allreduce(&mine, &rmax, 1, MPI_DOUBLE, MPI_MAX, world);
  double ghost = comm->get_comm_cutoff();
  if (comm->me == 0 && ghost < 4.0 * rmax)
    error->warning(FLERR,
                   "fix densify/store: ghost cutoff {} < 4 r_max = {}: radical cells near "
                   "rank and periodic boundaries may be wrong; set comm_modify cutoff (6 r_max)",
                   ghost, 4.0 * rmax);
}

void FixDensifyStore::setup_pre_force(int)
{
  // The cells' bound on the radii, once per run (no collective per step).
  double mine = 0.0;
  for (int i = 0; i < atom->nlocal; i++) mine = std::max(mine, atom->radius[i]);
  MPI_Allreduce(&mine, &cells_rmax, 1, MPI_DOUBLE, MPI_MAX, world);
  // Right after a restart, rho is the restart's (the densities the
  // uninterrupted run holds at this step); later setups recompute it.
  if (!holding()) densities();
  comm->forward_comm(this);
}

bool FixDensifyStore::holding() const
{
  return hold_setup && update->setupflag;
}

/* The first step after a restart integrates the restart's forces: the setup
 * evaluation of other fixes (fix damping/cundall's sign of f.v with the full
 * step's velocity) would not give the uninterrupted run's forces. */
void FixDensifyStore::initial_integrate(int)
{
  if (!hold_setup) return;
  double **f = atom->f;
  double **torque = atom->torque;
  for (int i = 0; i < atom->nlocal; i++)
    for (int k = 0; k < 3; k++) {
      f[i][k] = f_restart[i][k];
      if (torque) torque[i][k] = f_restart[i][3 + k];
    }
}

void FixDensifyStore::pre_force(int)
{
  hold_setup = 0;
  if (cells_every ? update->ntimestep % cells_every == 0
                  : !voronoi_id.empty() && update->ntimestep % voronoi_every == 0)
    densities();
  comm->forward_comm(this);
}

void FixDensifyStore::densities()
{
  if (cells_every)
    densities_from_cells();
  else if (!voronoi_id.empty())
    densities_from_voronoi();
}

/* Step 3, `cells`: bins of half the ghost cutoff over the owned and ghost
 * atoms; for each owned atom the atoms (and images) closer than the cutoff,
 * in bin order (the cell sorts them), and its box relative to it. */
void FixDensifyStore::densities_from_cells()
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  const double range = comm->get_comm_cutoff();
  const double r_max = cells_rmax;
  if (nlocal == 0) return;
  for (int i = 0; i < nall; i++)
    if (radius[i] > r_max)
      error->one(FLERR,
                 "fix densify/store: cells: atom {} has radius {} > {}, the largest at the "
                 "run's setup (radii may not grow during a run)",
                 tag[i], radius[i], r_max);
  double lo[3], hi[3];
  for (int a = 0; a < 3; a++) {
    lo[a] = hi[a] = x[0][a];
    for (int i = 1; i < nall; i++) {
      lo[a] = std::min(lo[a], x[i][a]);
      hi[a] = std::max(hi[a], x[i][a]);
    }
  }
  // Bins of at least half the range (the +-2 bins scanned cover it), grown
  // while there would be more than 8 bins an atom (a sparse rank).
  double bin = 0.5 * range;
  int nb[3];
  for (;;) {
    double cells = 1.0;
    for (int a = 0; a < 3; a++) {
      nb[a] = std::max(1, (int) std::min(1e6, std::floor((hi[a] - lo[a]) / bin) + 1.0));
      cells *= nb[a];
    }
    if (cells <= std::max(27.0, 8.0 * nall)) break;
    bin *= 2.0;
  }
  auto bin_of = [&](const double *p, int a) {
    return std::min(nb[a] - 1, std::max(0, (int) std::floor((p[a] - lo[a]) / bin)));
  };
  // Atoms by bin: counting sort (head offsets, then members).
  std::vector<int> start((size_t) nb[0] * nb[1] * nb[2] + 1, 0), member(nall);
  auto flat = [&](int bx, int by, int bz) { return ((size_t) bz * nb[1] + by) * nb[0] + bx; };
  for (int i = 0; i < nall; i++) start[flat(bin_of(x[i], 0), bin_of(x[i], 1), bin_of(x[i], 2)) + 1]++;
  for (size_t b = 1; b < start.size(); b++) start[b] += start[b - 1];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i = 0; i < nall; i++)
      member[fill[flat(bin_of(x[i], 0), bin_of(x[i], 1), bin_of(x[i], 2))]++] = i;
  }
  // Two shells: the near one (within 3.5 r_max, about 60 candidates in a
  // dense packing) closes almost every cell; only if it cannot is the cell
  // clipped again with every candidate within the range. The cell is the
  // same either way: both lists hold every sphere up to their radius, sorted
  // alike, and the first stops before it runs out.
  const double near = std::min(range, 3.5 * r_max);
  std::vector<double> branch, radii, far_branch, far_radii;
  std::vector<uint64_t> keys, far_keys;
  const double range2 = range * range, near2 = near * near;
  char err[512];
  for (int i = 0; i < nlocal; i++) {
    branch.clear();
    radii.clear();
    keys.clear();
    far_branch.clear();
    far_radii.clear();
    far_keys.clear();
    int b[3] = {bin_of(x[i], 0), bin_of(x[i], 1), bin_of(x[i], 2)};
    for (int bz = std::max(0, b[2] - 2); bz <= std::min(nb[2] - 1, b[2] + 2); bz++)
      for (int by = std::max(0, b[1] - 2); by <= std::min(nb[1] - 1, b[1] + 2); by++)
        for (int bx = std::max(0, b[0] - 2); bx <= std::min(nb[0] - 1, b[0] + 2); bx++) {
          size_t c = flat(bx, by, bz);
          for (int m = start[c]; m < start[c + 1]; m++) {
            int j = member[m];
            if (j == i) continue;
            double d[3] = {x[j][0] - x[i][0], x[j][1] - x[i][1], x[j][2] - x[i][2]};
            double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if (d2 >= range2) continue;
            const bool is_near = d2 < near2;
            std::vector<double> &to_branch = is_near ? branch : far_branch;
            to_branch.insert(to_branch.end(), d, d + 3);
            (is_near ? radii : far_radii).push_back(radius[j]);
            (is_near ? keys : far_keys).push_back((uint64_t) tag[j]);
          }
        }
    double box_lo[3], box_hi[3];
    for (int a = 0; a < 3; a++) {
      if (domain->periodicity[a]) {
        box_lo[a] = -0.5 * domain->prd[a];
        box_hi[a] = 0.5 * domain->prd[a];
      } else {
        box_lo[a] = domain->boxlo[a] - x[i][a];
        box_hi[a] = domain->boxhi[a] - x[i][a];
      }
    }
    double v = 0.0, reach = 0.0;
    int rc = densify_radical_cell_volume(radius[i], r_max, near, box_lo, box_hi, radii.size(),
                                         branch.data(), radii.data(), keys.data(), &v, &reach,
                                         err, sizeof err);
    if (rc == DENSIFY_ERR_UNRESOLVED && near < range) {
      branch.insert(branch.end(), far_branch.begin(), far_branch.end());
      radii.insert(radii.end(), far_radii.begin(), far_radii.end());
      keys.insert(keys.end(), far_keys.begin(), far_keys.end());
      rc = densify_radical_cell_volume(radius[i], r_max, range, box_lo, box_hi, radii.size(),
                                       branch.data(), radii.data(), keys.data(), &v, &reach, err,
                                       sizeof err);
    }
    if (rc != DENSIFY_OK)
      error->one(FLERR,
                 "fix densify/store: cells: atom {} at ({}, {}, {}), {} candidates: {} "
                 "(the range is the ghost cutoff: comm_modify cutoff)",
                 tag[i], x[i][0], x[i][1], x[i][2], radii.size(), err);
    double r = radius[i];
    rho[i] = 4.0 / 3.0 * M_PI * (r * r * r) / v;
  }
}

void FixDensifyStore::densities_from_voronoi()
{
  Compute *c = modify->get_compute_by_id(voronoi_id);
  if (c->invoked_peratom != update->ntimestep) c->compute_peratom();
  const double *radius = atom->radius;
  for (int i = 0; i < atom->nlocal; i++) {
    double v = c->array_atom[i][0];
    if (!(v > 0.0))
      error->one(FLERR, "fix densify/store: atom {} has cell volume {} from compute {}",
                 atom->tag[i], v, voronoi_id);
    double r = radius[i];
    rho[i] = 4.0 / 3.0 * M_PI * (r * r * r) / v;
  }
}

int FixDensifyStore::find(int i, tagint p) const
{
  for (int k = 0; k < npartner[i]; k++)
    if (partner[i][k] == p) return k;
  return -1;
}

int FixDensifyStore::add(int i, tagint p)
{
  int k = npartner[i];
  if (k >= maxcontacts)
    error->one(FLERR,
               "fix densify/store: atom {} has more than maxcontacts = {} contacts; raise "
               "maxcontacts",
               atom->tag[i], maxcontacts);
  densify_contact_state s = densify_contact_new();
  densify_update u = {0.0, 0, 0};
  partner[i][k] = p;
  densify_store_state(&hist[i][k * HIST_N], s, u);
  npartner[i] = k + 1;
  return k;
}

/* The state file of step 2 (module comment); every rank reads it and keeps
 * its own atoms. */
void FixDensifyStore::read_state(const std::string &path)
{
  std::ifstream in(path);
  if (!in) error->all(FLERR, "fix densify/store: cannot open state file {}", path);
  std::unordered_map<tagint, int> local;
  for (int i = 0; i < atom->nlocal; i++) local[atom->tag[i]] = i;
  std::string line;
  int lineno = 0;
  auto next = [&]() -> std::istringstream {
    while (std::getline(in, line)) {
      lineno++;
      if (!line.empty() && line[0] != '#') return std::istringstream(line);
    }
    error->all(FLERR, "{}: ends early at line {}", path, lineno);
  };
  auto bad = [&](const std::string &field, const std::string &value) {
    error->all(FLERR, "{}: line {}: field {} = '{}': {}", path, lineno, field, value,
               "not a valid value");
  };
  auto number = [&](std::istringstream &s, const char *field) -> double {
    std::string t;
    if (!(s >> t)) bad(field, "");
    char *end = nullptr;
    double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0' || std::isnan(v)) bad(field, t);
    return v;
  };
  auto header = [&](const char *key) -> long {
    std::istringstream s = next();
    std::string k;
    long n = -1;
    if (!(s >> k) || k != key || !(s >> n) || n < 0) bad(key, line);
    return n;
  };
  {
    std::istringstream s = next();
    std::string f, v;
    int version = 0;
    if (!(s >> f >> v >> version) || f != "format" || v != "densify-lammps-state" || version != 1)
      bad("format", line);
  }
  long natoms = header("atoms");
  bigint found = 0;
  for (long a = 0; a < natoms; a++) {
    std::istringstream s = next();
    double tag = number(s, "tag");
    double r = number(s, "rho");
    auto it = local.find((tagint) tag);
    if (it != local.end()) {
      rho[it->second] = r;
      found++;
    }
  }
  bigint all = 0;
  MPI_Allreduce(&found, &all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (all != natoms || natoms != atom->natoms)
    error->all(FLERR, "{}: lists {} atoms of which {} are in the system of {} atoms", path, natoms,
               all, atom->natoms);
  long ncontacts = header("contacts");
  for (long c = 0; c < ncontacts; c++) {
    std::istringstream s = next();
    tagint ti = (tagint) number(s, "tag");
    std::string p;
    if (!(s >> p)) bad("partner", "");
    tagint tj;
    if (p.size() == 2 && p[0] == 'w' && p[1] >= '0' && p[1] <= '5')
      tj = -(tagint) (p[1] - '0') - 1;
    else {
      char *end = nullptr;
      tj = (tagint) std::strtoll(p.c_str(), &end, 10);
      if (*end != '\0' || tj <= 0) bad("partner", p);
    }
    double v[5];
    const char *names[5] = {"h", "force", "rho", "rho0", "closed"};
    for (int k = 0; k < 5; k++) v[k] = number(s, names[k]);
    if (v[4] != 0.0 && v[4] != 1.0) bad("closed", std::to_string(v[4]));
    auto put = [&](tagint owner, tagint other) {
      auto it = local.find(owner);
      if (it == local.end()) return;
      int i = it->second;
      if (find(i, other) >= 0)
        error->one(FLERR, "{}: line {}: contact {} {} listed twice", path, lineno, owner, other);
      int k = add(i, other);
      double *h = &hist[i][k * HIST_N];
      h[HIST_H] = v[0];
      h[HIST_F] = v[1];
      h[HIST_RHO] = v[2];
      h[HIST_RHO0] = v[3];
      h[HIST_CLOSED] = v[4];
    };
    put(ti, tj);
    if (tj > 0) put(tj, ti);
  }
}

double FixDensifyStore::memory_usage()
{
  return (double) atom->nmax * (7 * sizeof(double) + sizeof(int) + maxcontacts * sizeof(tagint) +
                                maxcontacts * HIST_N * sizeof(double));
}

void FixDensifyStore::grow_arrays(int nmax)
{
  memory->grow(rho, nmax, "densify/store:rho");
  vector_atom = rho;
  memory->grow(npartner, nmax, "densify/store:npartner");
  memory->grow(partner, nmax, maxcontacts, "densify/store:partner");
  memory->grow(hist, nmax, maxcontacts * HIST_N, "densify/store:hist");
  memory->grow(f_restart, nmax, 6, "densify/store:f_restart");
}

void FixDensifyStore::set_arrays(int i)
{
  rho[i] = rho_default;
  npartner[i] = 0;
  for (int k = 0; k < 6; k++) f_restart[i][k] = 0.0;
}

void FixDensifyStore::copy_arrays(int i, int j, int)
{
  rho[j] = rho[i];
  for (int k = 0; k < 6; k++) f_restart[j][k] = f_restart[i][k];
  npartner[j] = npartner[i];
  for (int k = 0; k < npartner[i]; k++) {
    partner[j][k] = partner[i][k];
    for (int v = 0; v < HIST_N; v++) hist[j][k * HIST_N + v] = hist[i][k * HIST_N + v];
  }
}

int FixDensifyStore::pack_exchange(int i, double *buf)
{
  int m = 0;
  buf[m++] = rho[i];
  if (hold_setup)
    for (int k = 0; k < 6; k++) buf[m++] = f_restart[i][k];
  buf[m++] = npartner[i];
  for (int k = 0; k < npartner[i]; k++) {
    buf[m++] = (double) partner[i][k];
    for (int v = 0; v < HIST_N; v++) buf[m++] = hist[i][k * HIST_N + v];
  }
  return m;
}

int FixDensifyStore::unpack_exchange(int i, double *buf)
{
  int m = 0;
  rho[i] = buf[m++];
  if (hold_setup)
    for (int k = 0; k < 6; k++) f_restart[i][k] = buf[m++];
  npartner[i] = (int) buf[m++];
  for (int k = 0; k < npartner[i]; k++) {
    partner[i][k] = (tagint) buf[m++];
    for (int v = 0; v < HIST_N; v++) hist[i][k * HIST_N + v] = buf[m++];
  }
  return m;
}

int FixDensifyStore::pack_forward_comm(int n, int *list, double *buf, int, int *)
{
  for (int k = 0; k < n; k++) buf[k] = rho[list[k]];
  return n;
}

void FixDensifyStore::unpack_forward_comm(int n, int first, double *buf)
{
  for (int k = 0; k < n; k++) rho[first + k] = buf[k];
}

/* Per-atom restart record (step 5): its length, the layout tag, rho, the
 * atom's force and torque, the contact count, then per contact the partner
 * and the HIST_N values. */
static constexpr double RESTART_LAYOUT = 35100 + HIST_N;  // densify restart 1, HIST_N values
static constexpr int RESTART_HEAD = 10;

int FixDensifyStore::pack_restart(int i, double *buf)
{
  int m = 1;
  buf[m++] = RESTART_LAYOUT;
  buf[m++] = rho[i];
  for (int k = 0; k < 3; k++) buf[m++] = atom->f[i][k];
  for (int k = 0; k < 3; k++) buf[m++] = atom->torque ? atom->torque[i][k] : 0.0;
  buf[m++] = npartner[i];
  for (int k = 0; k < npartner[i]; k++) {
    buf[m++] = (double) partner[i][k];
    for (int v = 0; v < HIST_N; v++) buf[m++] = hist[i][k * HIST_N + v];
  }
  buf[0] = m;
  return m;
}

void FixDensifyStore::unpack_restart(int i, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += (int) extra[i][m];
  const double *buf = &extra[i][m];
  int len = (int) buf[0];
  if (len < RESTART_HEAD || buf[1] != RESTART_LAYOUT)
    error->one(FLERR,
               "fix {} densify/store: atom {}: the restart file's record of this fix is not "
               "densify's contact history layout {} (found {}); it was written by another "
               "plugin version",
               id, atom->tag[i], RESTART_LAYOUT, len < 2 ? -1.0 : buf[1]);
  int n = (int) buf[RESTART_HEAD - 1];
  if (n < 0 || len != RESTART_HEAD + n * (1 + HIST_N))
    error->one(FLERR, "fix {} densify/store: atom {}: a truncated restart record", id,
               atom->tag[i]);
  if (n > maxcontacts)
    error->one(FLERR,
               "fix {} densify/store: atom {} has {} contacts in the restart file, more than "
               "maxcontacts = {}; raise maxcontacts",
               id, atom->tag[i], n, maxcontacts);
  rho[i] = buf[2];
  for (int k = 0; k < 6; k++) f_restart[i][k] = buf[3 + k];
  npartner[i] = n;
  int q = RESTART_HEAD;
  for (int k = 0; k < n; k++) {
    partner[i][k] = (tagint) buf[q++];
    for (int v = 0; v < HIST_N; v++) hist[i][k * HIST_N + v] = buf[q++];
  }
  restored = 1;
}

int FixDensifyStore::size_restart(int i)
{
  return RESTART_HEAD + npartner[i] * (1 + HIST_N);
}

int FixDensifyStore::maxsize_restart()
{
  return RESTART_HEAD + maxcontacts * (1 + HIST_N);
}
