#!/bin/sh
# Install the Debian packages named on the command line if any is missing.
# Runs `apt-get update` first, as a fresh Debian 12 machine needs.
set -eu
# make -j runs several of these at once: one apt/dpkg at a time.
if [ -z "${INSTALL_DEBS_LOCKED:-}" ] && command -v flock >/dev/null 2>&1; then
    mkdir -p "${TMPDIR:-/tmp}"
    INSTALL_DEBS_LOCKED=1 exec flock "${TMPDIR:-/tmp}/brake-install-debs.lock" sh "$0" "$@"
fi
missing=""
for p in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
if [ -z "$missing" ]; then
    echo "debs: all present ($*)"
    exit 0
fi
echo "debs: installing:$missing"
if [ "$(id -u)" -eq 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
else
    echo "install_debs.sh: missing Debian packages:$missing (run as root or install them)" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $missing
