#!/usr/bin/env bash
# The driver on decks and machines that used to hang, crash or lose data
# (issue 15): every case must end, on every rank, with exit code 0, 1 or 2
# and one clear message. Usage: test_reliability.sh FLUCTUS SOURCE_DIR WORK_DIR [MPIEXEC]
set -uo pipefail
fluctus=$1 src=$2 work=$3 mpiexec=${4:-}
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# A rank that failed waits this long for the others before stopping the job.
export FLUCTUS_ERROR_TIMEOUT=5
failures=0 passes=0
pass() { passes=$((passes + 1)); }
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect CODE "output substring" command...
expect() {
  local code=$1 pattern=$2; shift 2
  "$@" >out.txt 2>err.txt
  local rc=$?
  if [[ $rc -ne $code ]]; then fail "'$*' exited $rc, expected $code; stderr: $(head -c 2000 err.txt)"; return 1; fi
  if [[ -n $pattern ]] && ! grep -qF -- "$pattern" err.txt out.txt; then
    fail "'$*': output lacks '$pattern'; stdout: $(head -c 500 out.txt) stderr: $(head -c 2000 err.txt)"; return 1
  fi
  pass
}
# on N command...: the command on N ranks (without MPI, on 1 rank only),
# under a 60 s timeout (a hang exits 124).
on() {
  local n=$1; shift
  if [[ -n $mpiexec ]]; then timeout 60 "$mpiexec" -n "$n" "$@"; else timeout 60 "$@"; fi
}
ranks="1"; [[ -n $mpiexec ]] && ranks="1 2"

cat > good.toml <<'TOML'
[run]
name = "probe"
steps = 20
dt = 0.5
seed = 11
[grid]
cells = [8, 8, 4]
length = [8.0, 8.0, 4.0]
[output]
dir = "out"
every = 10
checkpoint_every = 10
keep_checkpoints = 1
diagnostics_every = 5
[log]
progress_every = 10
level = "quiet"
[noise_probe]
passes = 1
TOML

# --- Hangs -------------------------------------------------------------------
# A walled direction with one cell per rank: the first rank has no low
# neighbour, the others do; every rank must refuse the layout (exit 2).
if [[ -n $mpiexec ]]; then
  walls="$src/examples/walls.toml"
  expect 2 "exceeds the 1 cells per rank along x" on 2 "$fluctus" check "$walls" --set 'grid.cells=[2,1,1]'
  expect 2 "exceeds the 1 cells per rank along x" on 4 "$fluctus" check "$walls" --set 'grid.cells=[4,1,1]'
  expect 2 "cells per rank along x" on 2 "$fluctus" check "$walls" --set 'grid.cells=[2,1,1]' \
    --set 'continuum.scheme="staggered"'
  expect 2 "exceeds the 1 cells per rank along x" on 2 "$fluctus" run "$walls" --set 'grid.cells=[2,1,1]' \
    --set 'output.dir="walls_out"'
  [[ $(grep -c "cells per rank" err.txt) -eq 1 ]] && pass || fail "walled error printed $(grep -c 'cells per rank' err.txt) times"
fi

# A fault found on one rank only (rank 0 makes the output directory): every
# rank exits 2 with the key named, none is left waiting.
for n in $ranks; do
  expect 2 "output.dir: cannot create the directory" on "$n" "$fluctus" run good.toml --set 'output.dir="/proc/x"'
done

# Disk full during a checkpoint, on 1 and 2 ranks (a 64 KiB tmpfs in a private
# mount namespace): exit 1 on every rank, the file named, no .part left, the
# earlier outputs intact.
if unshare -m true 2>/dev/null; then userns=""; elif unshare -rm true 2>/dev/null; then userns="-r"; else userns=none; fi
if [[ $userns == none ]]; then
  echo "SKIP: disk-full cases (no mount namespace: unshare -m and unshare -rm both fail)"
else
  for n in $ranks; do
    rm -rf small && mkdir small
    full_cmd="mount -t tmpfs -o size=64k tmpfs small && cd small && $(printf '%q ' on "$n" "$fluctus" run ../good.toml); \
rc=\$?; ls -la out > ../listing.txt; for f in out/*.h5; do h5dump -H \$f > /dev/null 2>&1 || echo \"unreadable \$f\"; done >> ../listing.txt; exit \$rc"
    expect 1 "(is the disk full, or a file-size limit reached?)" timeout 120 unshare -m $userns bash -c "$(declare -f on); mpiexec=$mpiexec; $full_cmd"
    grep -Eq "error: out/[a-z_0-9]+\.h5: cannot (write|flush)" err.txt && pass ||
      fail "disk full on $n rank(s): the file is not named in $(cat err.txt)"
    grep -q '\.part' listing.txt && fail "disk full on $n rank(s) left a partial file: $(cat listing.txt)" || pass
    grep -q 'unreadable' listing.txt && fail "disk full on $n rank(s): $(cat listing.txt)" || pass
    for f in probe_00000000.h5 probe_00000010.h5; do
      grep -q " $f\$" listing.txt && pass || fail "disk full on $n rank(s): $f is missing: $(cat listing.txt)"
    done
  done
fi

echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
