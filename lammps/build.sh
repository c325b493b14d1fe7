#!/usr/bin/env bash
# Build the densify LAMMPS plugin (lammps/README.md):
#   lammps/build.sh            -> lammps/build/densify_lammps.so
# 1. the C ABI of the law as a static library (cargo, release), unless
#    DENSIFY_CAPI_LIB names one already built;
# 2. the plugin, compiled by the pinned wheel's mpicxx against the wheel's
#    LAMMPS headers and liblammps.so.0 (LAMMPS_DIR overrides the wheel's
#    package directory; OUT the output file).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
lammps_dir="${LAMMPS_DIR:-$(python3 -c 'import importlib.util as u; print(u.find_spec("lammps").submodule_search_locations[0])')}"
[ -f "$lammps_dir/include/lammps/pair.h" ] || { echo "build.sh: no LAMMPS headers in $lammps_dir/include/lammps (pip install lammps==2025.7.22.4.0)" >&2; exit 2; }
capi="${DENSIFY_CAPI_LIB:-}"
if [ -z "$capi" ]; then
  (cd "$root" && cargo build --release -p densify-law-capi)
  capi="$root/target/release/libdensify_law_capi.a"
fi
[ -f "$capi" ] || { echo "build.sh: no static library $capi" >&2; exit 2; }
out="${OUT:-$here/build/densify_lammps.so}"
mkdir -p "$(dirname "$out")"
mpicxx -std=c++17 -O2 -fPIC -shared -Wall -Wextra -DLAMMPS_SMALLBIG \
  -I"$lammps_dir/include/lammps" -I"$root/crates/law-capi/include" \
  "$here"/densify_plugin.cpp "$here"/pair_densify.cpp "$here"/fix_densify_store.cpp "$here"/fix_densify_wall.cpp \
  "$capi" -L"$lammps_dir" -l:liblammps.so.0 -Wl,-rpath,"$lammps_dir" -lpthread -ldl -lm \
  -o "$out"
echo "$out"
