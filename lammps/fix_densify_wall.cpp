/* fix densify/wall: rigid frictionless plane walls on the non-periodic
 * faces of the box, with the pair style's law and densify's mirror
 * convention (docs/design.md §2; densify_lammps.h).
 *
 *   fix ID group densify/wall
 *
 * For each owned atom i of the group and each wall w = 2 axis + side on a
 * non-periodic axis, every step (and at setup):
 * 1. gap g = x_i - lo (side 0) or hi - x_i (side 1), at the box's current
 *    faces (they move with fix deform or change_box);
 * 2. a candidate when g < r_i + skin (its entry, partner -(w+1), is kept in
 *    fix densify/store; farther, the entry is dropped);
 * 3. h = 2 (r_i - g), pair radius r_i, pair density rho_i; the same Rust
 *    update as a pair (densify_law_update);
 * 4. the force F pushes the atom into the box.
 * In the first setup after a restart (FixDensifyStore::holding()) steps 2
 * and 3 are skipped: the stored state's force is applied as it is.
 * The global vector of the fix (11 values): [1]-[6] the total force on each
 * of the six walls (N), 0 for periodic faces; over the closed wall contacts
 * [7] their number, [8] the sum and [9] the largest of their h (= 2 delta),
 * [10] their elastic energy F^2/(4 S) (the half of a pair with the mirror
 * image: dF/d delta = 2 S) and [11] the number capped in their last update. */
#include "densify_lammps.h"

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "neighbor.h"

#include <algorithm>

using namespace LAMMPS_NS;
using namespace FixConst;

FixDensifyWall::FixDensifyWall(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), pair(nullptr), force_flag(0)
{
  if (narg != 3) error->all(FLERR, "fix densify/wall takes no arguments: fix ID group densify/wall");
  vector_flag = 1;
  size_vector = 11;
  global_freq = 1;
  extvector = 1;
  for (int w = 0; w < NWALLSUM; w++) wall_force[w] = wall_force_all[w] = 0.0;
  h_max = h_max_all = 0.0;
}

int FixDensifyWall::setmask()
{
  return POST_FORCE;
}

void FixDensifyWall::init()
{
  pair = dynamic_cast<PairDensify *>(force->pair_match("densify", 1));
  if (!pair) error->all(FLERR, "fix densify/wall needs pair_style densify");
  if (domain->triclinic) error->all(FLERR, "fix densify/wall needs an orthogonal box");
}

void FixDensifyWall::setup(int vflag)
{
  post_force(vflag);
}

void FixDensifyWall::post_force(int)
{
  FixDensifyStore *store = pair->store;
  double **x = atom->x;
  double **f = atom->f;
  const double *radius = atom->radius;
  const int *mask = atom->mask;
  force_flag = 0;
  for (int w = 0; w < NWALLSUM; w++) wall_force[w] = 0.0;
  h_max = 0.0;
  const bool hold = store->holding();
  // The force of a closed contact of atom i with wall w, and its sums.
  auto tally = [&](int i, int w, double h, double force, const densify_update &u) {
    f[i][w / 2] += (w & 1) == 0 ? force : -force;
    wall_force[w] += force;
    if (h > 0.0) {
      wall_force[6] += 1.0;
      wall_force[7] += h;
      h_max = std::max(h_max, h);
      if (u.stiffness > 0.0) wall_force[8] += 0.25 * force * force / u.stiffness;
      wall_force[9] += u.capped ? 1.0 : 0.0;
    }
  };
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    double r = radius[i];
    for (int w = 0; w < 6; w++) {
      int axis = w / 2;
      if (domain->periodicity[axis]) continue;
      double gap = (w & 1) == 0 ? x[i][axis] - domain->boxlo[axis] : domain->boxhi[axis] - x[i][axis];
      tagint p = -(tagint) w - 1;
      int k = store->find(i, p);
      if (hold) {
        // The first setup after a restart: the restart's state as it is.
        if (k < 0) continue;
        const double *hist = &store->hist[i][k * HIST_N];
        if (hist[HIST_CLOSED] == 0.0) continue;
        densify_update u = {hist[HIST_S], hist[HIST_CAPPED] != 0.0 ? 1 : 0, 0};
        tally(i, w, hist[HIST_H], hist[HIST_F], u);
        continue;
      }
      if (gap >= r + neighbor->skin) {
        if (k >= 0) store->compact(i, [&](int q) { return q != k; });
        continue;
      }
      if (k < 0) k = store->add(i, p);
      double h = 2.0 * (r - gap);
      double *hist = &store->hist[i][k * HIST_N];
      densify_contact_state s = densify_state_of(hist);
      densify_update u;
      if (densify_law_update(pair->law, r, h, store->rho[i], &s, &u) != DENSIFY_OK)
        error->one(FLERR, "fix densify/wall: atom {} wall {}: bad contact h = {} R = {} rho = {}",
                   atom->tag[i], w, h, r, store->rho[i]);
      densify_store_state(hist, s, u);
      if (!s.closed) continue;
      tally(i, w, h, s.force, u);
    }
  }
}

double FixDensifyWall::compute_vector(int n)
{
  if (force_flag == 0) {
    MPI_Allreduce(wall_force, wall_force_all, NWALLSUM, MPI_DOUBLE, MPI_SUM, world);
    MPI_Allreduce(&h_max, &h_max_all, 1, MPI_DOUBLE, MPI_MAX, world);
    force_flag = 1;
  }
  if (n < 8) return wall_force_all[n];
  if (n == 8) return h_max_all;
  return wall_force_all[n - 1];
}
