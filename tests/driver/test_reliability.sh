#!/usr/bin/env bash
# The driver on decks and machines that used to hang, crash or lose data
# (issue 15): every case must end, on every rank, with exit code 0, 1 or 2
# and one clear message. Usage: test_reliability.sh FLUCTUS SOURCE_DIR WORK_DIR [MPIEXEC]
set -uo pipefail
fluctus=$1 src=$2 work=$3 mpiexec=${4:-}
source "$src/tests/driver/driver_support.sh"
# A rank that failed waits this long for the others before stopping the job.
export FLUCTUS_ERROR_TIMEOUT=5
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
  expect 2 "output.dir: \"/proc/x\" cannot hold the outputs" on "$n" "$fluctus" run good.toml --set 'output.dir="/proc/x"'
  expect 2 "output.dir: \"/proc/x\" cannot hold the outputs" on "$n" "$fluctus" check good.toml --set 'output.dir="/proc/x"'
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

# --- Bad input ----------------------------------------------------------------
echo x > a_file
expect 2 "output.dir: \"a_file/out\" cannot hold the outputs" on 1 "$fluctus" check good.toml --set 'output.dir="a_file/out"'
expect 2 "output.dir: must not be empty" on 1 "$fluctus" check good.toml --set 'output.dir=""'
expect 2 "run.name: must not contain control characters" on 1 "$fluctus" check good.toml --set 'run.name="x\u0000y"'
expect 2 "/dev/zero: not a regular file" on 1 "$fluctus" check /dev/zero
head -c 5000000 /dev/zero | tr '\0' '#' > huge.toml
expect 2 "huge.toml: deck file larger than 4 MiB" on 1 "$fluctus" check huge.toml

# Misleading messages: the key at fault, "out of range" for numbers TOML cannot hold.
expect 2 "grid.cells: the grid has no active direction" on 1 "$fluctus" check "$src/examples/walls.toml" \
  --set 'grid.cells=[1,1,1]'
expect 2 "run.steps: value 99999999999999999999 out of range" on 1 "$fluctus" check good.toml \
  --set run.steps=99999999999999999999
expect 2 "run.dt: value 1e400 out of range" on 1 "$fluctus" check good.toml --set run.dt=1e400
expect 2 "grid.cells: needs at least 64000 GB per rank" on 1 "$fluctus" check good.toml --set 'grid.cells=[10000,10000,10000]'

# --- Crashes -----------------------------------------------------------------
# Long paths: Open MPI's shared-file-pointer components overflowed a buffer on
# them inside H5Fcreate. A 300-byte output directory works on 1 and 2 ranks; a
# 300-byte run.name (its file names exceed 255 bytes) is refused clearly.
long_dir=$(printf 'd%.0s' {1..150})/$(printf 'e%.0s' {1..149})
long_name=$(printf 'n%.0s' {1..300})
for n in $ranks; do
  rm -rf "${long_dir%%/*}"
  expect 0 "" on "$n" "$fluctus" run good.toml --set "output.dir=\"$long_dir\"" --set run.steps=10
  [[ -f $long_dir/probe_00000010.h5 && -f $long_dir/checkpoint_00000010.h5 ]] && pass || fail "no output under the long path on $n rank(s)"
  expect 2 "run.name: is 300 bytes long; at most 200" on "$n" "$fluctus" run good.toml --set "run.name=\"$long_name\""
done
# Physical keys whose arithmetic overflowed (a segfault in the NTC collisions).
dsmc="$src/examples/dsmc_equilibrium.toml"
expect 2 "particles.diameter: value 1e+155 out of range" on 1 "$fluctus" check "$dsmc" --set particles.diameter=1e155
expect 2 "grid.length[0]: value 1e+104 out of range" on 1 "$fluctus" check "$dsmc" --set 'grid.length=[1e104,1,1]'
expect 2 "continuum.kappa: value 1e+308 out of range" on 1 "$fluctus" check "$src/examples/walls.toml" \
  --set continuum.kappa=1e308 --set 'continuum.transport="constant"'
expect 2 "grid.length: gives a cell volume of" on 1 "$fluctus" check "$dsmc" --set 'grid.length=[1e-100,1e-100,1e-100]'
# At the bounds the run ends cleanly (exit 0, or 1 for a numerical fault).
for edge in particles.diameter=1e12 particles.diameter=1e-12 'grid.length=[1e12,1e12,1e12]' particles.density=1e12 \
            particles.temperature=1e-12 'particles.velocity=[1e12,0,0]'; do
  on 1 "$fluctus" run "$dsmc" --set "$edge" --set run.steps=2 --set 'output.dir="edge"' >out.txt 2>err.txt
  rc=$?
  [[ $rc -le 1 ]] && ! grep -q "internal error" err.txt && pass || fail "$edge: exit $rc: $(head -c 500 err.txt)"
done

# --- Data loss ---------------------------------------------------------------
# Checkpoint rotation: a second, shorter run in the same directory (another
# seed) keeps its own checkpoints (the first run's later steps sorted as newer
# and it deleted its own), leaves the first run's alone, and restarts.
rm -rf rot
expect 0 "" on 1 "$fluctus" run good.toml --set 'output.dir="rot"' --set run.steps=40 --set output.keep_checkpoints=2
expect 0 "" on 1 "$fluctus" run good.toml --set 'output.dir="rot"' --set run.steps=20 --set run.seed=5 \
  --set output.keep_checkpoints=2
for s in 10 20 30 40; do [[ -f rot/checkpoint_000000$s.h5 ]] && pass || fail "rotation: checkpoint $s deleted: $(ls rot)"; done
expect 0 "restarted from rot/checkpoint_00000020.h5" on 1 "$fluctus" run good.toml --set 'output.dir="rot"' \
  --set run.steps=30 --set run.seed=5 --set 'log.level="info"' --restart rot/checkpoint_00000020.h5

# A restart refuses a deck whose physics changed, naming the key; run.steps,
# output.* and log.* may change.
cat > dsmc.toml <<'TOML'
[run]
steps = 4
seed = 3
[grid]
cells = [4, 4, 4]
length = [4.0, 4.0, 4.0]
[output]
dir = "dsmc_out"
checkpoint_every = 2
keep_checkpoints = 5
[log]
level = "quiet"
[particles]
density = 0.1
particles_per_cell = 10
TOML
cat > llns.toml <<'TOML'
[run]
steps = 4
dt = 0.05
[grid]
cells = [8, 1, 1]
length = [8.0, 10.0, 10.0]
[output]
dir = "llns_out"
checkpoint_every = 2
keep_checkpoints = 5
[log]
level = "quiet"
[continuum]
chi = 0.1
eta = 1.0
kappa = 1.0
TOML
expect 0 "" on 1 "$fluctus" run dsmc.toml
expect 0 "" on 1 "$fluctus" run llns.toml
for change in particles.particles_per_cell=20 'particles.refinement=[2,2,2]' 'particles.collision_model="none"' \
              particles.seed=9 particles.diameter=0.5 run.seed=4; do
  expect 2 "cannot restart: ${change%%=*} is" on 1 "$fluctus" run dsmc.toml --set "$change" \
    --restart dsmc_out/checkpoint_00000002.h5
done
expect 2 "cannot restart: continuum.boundary_x_hi is \"periodic\" in the checkpoint's deck" on 1 "$fluctus" run llns.toml --set 'grid.periodic=[false,true,true]' \
  --set 'continuum.boundary_x_lo="slip_adiabatic"' --set 'continuum.boundary_x_hi="slip_adiabatic"' \
  --restart llns_out/checkpoint_00000002.h5
for change in 'continuum.scheme="staggered"' continuum.concentration=true continuum.noise=false \
              'continuum.transport="constant"' 'grid.cells=[16,1,1]'; do
  expect 2 "cannot restart: ${change%%=*} is" on 1 "$fluctus" run llns.toml --set "$change" \
    --restart llns_out/checkpoint_00000002.h5
done
expect 2 "cannot restart: this deck has a [noise_probe] section" on 1 "$fluctus" run llns.toml \
  --set noise_probe.passes=1 --restart llns_out/checkpoint_00000002.h5
expect 0 "" on 1 "$fluctus" run llns.toml --set run.steps=6 --set output.every=3 --set 'log.level="info"' \
  --set 'output.dir="llns_out2"' --restart llns_out/checkpoint_00000002.h5

# A killed run's partial files: this run's are removed on start, another's are
# left and named.
mkdir -p parts && echo x > parts/probe_00000010.h5.part && echo x > parts/checkpoint_00000010.h5.part &&
  echo x > parts/other_00000010.h5.part
expect 0 "partial files left in parts" on 1 "$fluctus" run good.toml --set 'output.dir="parts"' --set run.steps=5
[[ ! -e parts/probe_00000010.h5.part ]] && pass || fail "this run's stale .part file was kept"
[[ -e parts/other_00000010.h5.part && -e parts/checkpoint_00000010.h5.part ]] && pass || fail "another run's .part file was removed"
grep -q "checkpoint_00000010.h5.part" err.txt && pass || fail "the partial files left are not named: $(cat err.txt)"

echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
