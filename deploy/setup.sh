#!/usr/bin/env bash
# Installs the Debian 12 packages powdem needs, only those missing (idempotent: with
# everything present it changes nothing and needs no network).
set -euo pipefail
pkgs=(build-essential cmake pkg-config libeigen3-dev libzmq3-dev cppzmq-dev nlohmann-json3-dev
      libsqlite3-dev sqlite3 libspdlog-dev libgtest-dev libcli11-dev libvalijson-dev libpng-dev
      gnuplot-nox systemd)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
