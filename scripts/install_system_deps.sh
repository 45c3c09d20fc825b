#!/usr/bin/env bash
# System packages the test suite uses (Debian). Needs root; without root the
# tests that need them skip with a reason. iproute2 gives `ip netns` for the
# two-host TCP tests; slurmctld, slurmd and slurm-client a one-node SLURM for
# the tests of docs/cluster.md's srun and dask-jobqueue lines (tests/slurm.py).
set -euo pipefail
need=()
command -v ip >/dev/null 2>&1 || need+=(iproute2)
command -v slurmctld >/dev/null 2>&1 || need+=(slurmctld)
command -v slurmd >/dev/null 2>&1 || need+=(slurmd)
command -v srun >/dev/null 2>&1 || need+=(slurm-client)
if [ ${#need[@]} -eq 0 ]; then exit 0; fi
if [ "$(id -u)" != "0" ]; then
  echo "install_system_deps: not root; missing ${need[*]} (netns and SLURM tests will skip)" >&2
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq || true
apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null \
  || echo "install_system_deps: could not install ${need[*]} (those tests will skip)" >&2
