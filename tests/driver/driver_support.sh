# Sourced by the driver tests (test_driver.sh, test_reliability.sh) after they
# set fluctus, src, work and mpiexec: a clean work directory, MPI as root, and
# the pass/fail counters with `expect`.
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
failures=0 passes=0
pass() { passes=$((passes + 1)); }
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect CODE "output substring" command...: the exit code, and the substring
# in stdout or stderr. Returns 1 on a failure.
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
