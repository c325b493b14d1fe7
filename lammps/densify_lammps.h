/* densify LAMMPS plugin: the calibrated Harthong law (and Storakers') of
 * densify as a pair style and a wall fix, with per-contact history.
 * The law itself is densify's Rust code, called through the C ABI of
 * crates/law-capi (include/densify_law.h); this file only moves state
 * between LAMMPS and that ABI (docs/design.md §12).
 *
 * Part of densify (MIT OR Apache-2.0). Built against and loaded into LAMMPS,
 * which is GPL-2.0: a binary of this plugin loaded into LAMMPS is a work
 * based on LAMMPS and is distributed under the GPL-2.0 (lammps/README.md). */
#ifndef DENSIFY_LAMMPS_H
#define DENSIFY_LAMMPS_H

#include "densify_law.h"
#include "fix.h"
#include "pair.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

/* Values kept per contact, in this order. */
enum DensifyHistory {
  HIST_H = 0,   // approach of the last update (mm)
  HIST_F,       // normal force (N)
  HIST_RHO,     // pair density of the last update
  HIST_RHO0,    // pair density at detection
  HIST_CLOSED,  // 1 closed, 0 open
  HIST_S,       // stiffness of the last update (N/mm)
  HIST_CAPPED,  // 1 if the S2 cap applied in the last update
  HIST_N
};

/* Per-atom store: the density rho of each atom (forwarded to ghosts) and the
 * list of its contacts, each a partner (atom tag > 0, or -(w+1) for wall w
 * = 2 axis + side) with HIST_N values; migrates with the atom. */
class FixDensifyStore : public Fix {
 public:
  FixDensifyStore(class LAMMPS *, int, char **);
  ~FixDensifyStore() override;
  int setmask() override;
  void init() override;
  void setup_pre_force(int) override;
  void pre_force(int) override;
  void initial_integrate(int) override;
  double memory_usage() override;
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;

  /* Index of partner p in atom i's list, or -1. */
  int find(int i, tagint p) const;
  /* Index of a new open entry for partner p of atom i (error when full). */
  int add(int i, tagint p);
  /* Drop the entries k of atom i with keep(k) false (order kept). */
  template <class Keep> void compact(int i, Keep keep);

  int maxcontacts;
  double *rho;       // per atom
  int *npartner;     // per atom
  tagint **partner;  // per atom, maxcontacts
  double **hist;     // per atom, maxcontacts * HIST_N
  /* 1 when unpack_restart() gave this rank's atoms their histories (a rank
   * may own no atom: reduce over ranks). */
  int restored;
  /* From the first init() after a restart to the first step of a run: the
   * setup force evaluation neither recomputes rho nor advances a contact,
   * it applies the restart's state (the uninterrupted run's forces at this
   * step). A later run's setup advances again. */
  int hold_setup;
  bool holding() const;
  /* Per atom: force and torque written into the restart file (the ones the
   * step before it integrated, after every fix such as damping), put back
   * before the first step's integration after a restart. */
  double **f_restart;

 private:
  double rho_default;
  std::string state_file;
  std::string voronoi_id;  // compute voronoi/atom giving cell volumes, or ""
  int voronoi_every;
  int cells_every;      // densify's cells every N steps (`cells`), or 0
  double cells_rmax;    // the largest radius at the run's setup (`cells`)
  int restart_checked;  // init() after a restart has run
  void read_state(const std::string &path);
  void densities();  // step 3 by the chosen source (none: rho kept)
  void densities_from_cells();
  void densities_from_voronoi();
};

template <class Keep> void FixDensifyStore::compact(int i, Keep keep)
{
  int n = 0;
  for (int k = 0; k < npartner[i]; k++) {
    if (!keep(k)) continue;
    if (n != k) {
      partner[i][n] = partner[i][k];
      for (int v = 0; v < HIST_N; v++) hist[i][n * HIST_N + v] = hist[i][k * HIST_N + v];
    }
    n++;
  }
  npartner[i] = n;
}

/* Load a state entry into a densify_contact_state and back. */
densify_contact_state densify_state_of(const double *h);
void densify_store_state(double *h, const densify_contact_state &s, const densify_update &u);

class PairDensify : public Pair {
 public:
  PairDensify(class LAMMPS *);
  ~PairDensify() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;

  void write_restart(FILE *) override;
  void read_restart(FILE *) override;

  /* The law's responses to a fixed sequence of updates: equal for equal
   * laws, what a restart file records to refuse another law. */
  std::vector<double> fingerprint() const;

  densify_law *law;
  FixDensifyStore *store;
  std::string law_text;  // how the law was given, for the log

 private:
  double maxrad;
  std::vector<char> touched;  // per owned atom and entry, in compute()
  /* Per owned atom and entry, in compute(): the entry's force (3 values)
   * and whether it has one (step 3 of pair_densify.cpp). */
  std::vector<double> entry_force;
  std::vector<char> has_force;
  void allocate();
  /* Read from a restart file: the law and the store fix ID its contact
   * histories were written with, checked once in init_style(). */
  bool from_restart;
  std::string restart_law_text, restart_store_id;
  std::vector<double> restart_fingerprint;
};

/* Plane walls on the non-periodic faces of the box, mirror convention
 * h = 2 delta, pair radius r_i, pair density rho_i, the pair style's law. */
class FixDensifyWall : public Fix {
 public:
  FixDensifyWall(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_vector(int) override;

 private:
  PairDensify *pair;
  /* Summed over ranks: the six wall forces, the closed wall contacts, their
   * sum of h, elastic energy and capped count; h_max by MPI_MAX. */
  static constexpr int NWALLSUM = 10;
  double wall_force[NWALLSUM], wall_force_all[NWALLSUM];
  double h_max, h_max_all;
  int force_flag;
};

}  // namespace LAMMPS_NS

#endif
