#!/usr/bin/env bash
# Install the Debian packages of the infrastructure checks (tests/test_infra.py,
# docs/infrastructure.md) that are missing:
#
#   scripts/install_infra_packages.sh                 # munge slurm-wlm slurm-client chromium
#   scripts/install_infra_packages.sh chromium        # only these
#
# Needs root and apt-get. Several callers may run at once (.ci/run starts it in the
# background beside pip; scripts/slurm_local.sh and scripts/report_browser_check.py call
# it for their own packages): a lock file serialises them, and each one re-checks what is
# missing once it holds the lock, so the second caller usually finds nothing to do.
set -euo pipefail

packages=("$@")
[[ ${#packages[@]} -gt 0 ]] || packages=(munge slurm-wlm slurm-client chromium)

missing() {
    local p out=()
    for p in "${packages[@]}"; do
        dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^ii' || out+=("$p")
    done
    echo "${out[@]}"
}

[[ -z $(missing) ]] && exit 0
if [[ $(id -u) -ne 0 ]] || ! command -v apt-get >/dev/null 2>&1; then
    echo "install_infra_packages: need root and apt-get to install: $(missing)" >&2
    exit 2
fi

exec 9>/var/lock/deepdispatch-apt.lock
flock 9
todo=$(missing)
[[ -z $todo ]] && exit 0
echo "install_infra_packages: installing $todo with apt-get" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get -o DPkg::Lock::Timeout=600 update -qq
# shellcheck disable=SC2086  # one word per package
apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends $todo >/dev/null
# Debian's postinst scripts try to start munge and slurm through an init system; without
# one they fail quietly, which is fine: scripts/slurm_local.sh starts the daemons itself.
