/* Registration of the densify styles with LAMMPS's `plugin load`
 * (densify_lammps.h). The wheel of LAMMPS 22 Jul 2025 ships no
 * lammpsplugin.h, so the registration record is declared here to match
 * the layout that version's plugin loader reads: six pointers (version,
 * style, name, info, author, creator) and the DSO handle. */
#include "densify_lammps.h"

#include "lammps.h"

using namespace LAMMPS_NS;

// The LAMMPS version the plugin is built against (the pinned wheel); the
// loader compares it with the running LAMMPS's.
#ifndef DENSIFY_LAMMPS_VERSION
#define DENSIFY_LAMMPS_VERSION "22 Jul 2025"
#endif

extern "C" {
typedef void *(densify_factory_pair)(void *);
typedef void *(densify_factory_fix)(void *, int, char **);
typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    densify_factory_pair *v1;
    densify_factory_fix *v2;
    void *v3;
  } creator;
  void *handle;
} lammpsplugin_t;
typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
void lammpsplugin_init(void *lmp, void *handle, void *regfunc);
}

static Pair *make_pair(LAMMPS *lmp)
{
  return new PairDensify(lmp);
}
static Fix *make_store(LAMMPS *lmp, int narg, char **arg)
{
  return new FixDensifyStore(lmp, narg, arg);
}
static Fix *make_wall(LAMMPS *lmp, int narg, char **arg)
{
  return new FixDensifyWall(lmp, narg, arg);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto reg = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t p;
  p.version = DENSIFY_LAMMPS_VERSION;
  p.author = "densify";
  p.handle = handle;

  p.style = "pair";
  p.name = "densify";
  p.info = "densify pair style: calibrated Harthong/Storakers law with contact history";
  p.creator.v1 = (densify_factory_pair *) &make_pair;
  reg(&p, lmp);

  p.style = "fix";
  p.name = "densify/store";
  p.info = "densify per-atom densities and contact histories";
  p.creator.v2 = (densify_factory_fix *) &make_store;
  reg(&p, lmp);

  p.name = "densify/wall";
  p.info = "densify plane walls on the non-periodic box faces";
  p.creator.v2 = (densify_factory_fix *) &make_wall;
  reg(&p, lmp);
}
