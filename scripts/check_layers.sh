#!/usr/bin/env bash
# The layering rule (issue 12): no library includes a header of a higher layer. For each library
# folder, its sources (tests and benchmarks excluded: a module's tests may use a higher layer, the
# simulation, as their fixture) may include only the folders listed for it. Prints each violation
# and exits 1 if there is any; 0 when the tree is clean.
#
# The whole check is one grep per folder; the README states the same command.
set -uo pipefail
cd "$(dirname "$0")/.."

# folder : allowed include prefixes (besides its own folder)
declare -A ALLOWED=(
  [core]=""
  [calib]="core/"
  [datasets]="core/ calib/"
  [acquisition]="core/ calib/ datasets/"
  [transport]="core/ calib/ acquisition/point_region.h"
  [haptic_ctrl]="core/ calib/"
  [sim]="core/ calib/ datasets/ haptic_ctrl/"
  [local_station]="core/ calib/ datasets/ acquisition/point_region.h transport/ haptic_ctrl/ sim/"
  [anatomy]="core/ calib/ haptic_ctrl/"
)
# fuzz/ (issue 17) sits above every layer like apps/: its fuzz targets feed the parsers of all of
# them, so it is not in the table.
ORDER="core calib datasets acquisition transport haptic_ctrl sim local_station anatomy"

bad=0
for dir in $ORDER; do
  pattern="^(${dir}/"
  for a in ${ALLOWED[$dir]}; do pattern+="|${a//./\\.}"; done
  pattern+=")"
  # Every project include ("folder/...") in the folder's library sources.
  hits=$(grep -rnoE '#include "[a-z_]+/[^"]+"' "$dir" --include='*.h' --include='*.cc' \
           --exclude='*_test.cc' --exclude='*_benchmark.cc' |
         sed -E 's/#include "([^"]+)"/\1/' |
         awk -F: -v pat="$pattern" '{ if ($3 !~ pat) print $1 ":" $2 ": includes " $3 }')
  if [[ -n "$hits" ]]; then
    echo "$hits"
    bad=1
  fi
done
if ((bad)); then
  echo "check_layers: a library includes a header of a higher layer (see the layer table in README.md)" >&2
  exit 1
fi
echo "check_layers: no library includes a higher layer ($ORDER; apps/ and tests/ may include all)"
