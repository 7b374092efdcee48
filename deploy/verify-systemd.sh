#!/usr/bin/env bash
# Checks the systemd units as `cmake --install` installs them: installs the build tree into
# a temporary DESTDIR (prefix /usr/local, then /opt/powdem to show that the prefix is
# written into ExecStart), checks that each unit's ExecStart names an installed executable,
# and runs `systemd-analyze verify` on the units with their ExecStart paths pointed at the
# temporary tree (verify checks that the executables exist). No root needed, nothing
# outside the temporary folder is touched, systemd need not be running.
#   deploy/verify-systemd.sh [BUILD_DIR]      (default build/release)
# Exit 0: pass; 1: fail; 77: skipped (no systemd-analyze: apt-get install systemd).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build/release}" && pwd)"
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "verify-systemd: SKIP: systemd-analyze not found (Debian: apt-get install systemd)"
  exit 77
fi
tmp="$(mktemp -d "${TMPDIR:-/tmp}/powdem-verify-systemd.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "verify-systemd: FAIL: $*" >&2; exit 1; }

for prefix in /usr/local /opt/powdem; do
  dest="$tmp/dest${prefix//\//_}"
  DESTDIR="$dest" cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
    { cat "$tmp/install.log" >&2; fail "cmake --install --prefix $prefix"; }
  units="$dest$prefix/lib/systemd/system"
  check="$tmp/check${prefix//\//_}"
  mkdir -p "$check"
  for unit in powdemd.service powdem-worker@.service; do
    [ -f "$units/$unit" ] || fail "$prefix: $unit not installed in $prefix/lib/systemd/system"
    exe="$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$units/$unit")"
    [ "$exe" = "$prefix/bin/${unit%%[@.]*}" ] ||
      fail "$prefix: $unit: ExecStart=$exe is not under $prefix/bin"
    [ -x "$dest$exe" ] || fail "$prefix: $unit: ExecStart=$exe is not installed (looked for $dest$exe)"
    # verify looks for the executable on this host: point it at the temporary tree.
    sed "s|^ExecStart=$prefix/bin/|ExecStart=$dest$prefix/bin/|" "$units/$unit" >"$check/$unit"
  done
  [ -f "$dest$prefix/share/powdem/powdem.env" ] || fail "$prefix: share/powdem/powdem.env not installed"
  [ -x "$dest$prefix/bin/powdem" ] || fail "$prefix: bin/powdem not installed"
  # Any output (an unknown key, a bad specifier, a missing executable) counts as a failure.
  out="$(cd "$check" && systemd-analyze verify --man=no ./powdemd.service ./powdem-worker@.service 2>&1)" ||
    { echo "$out" >&2; fail "$prefix: systemd-analyze verify"; }
  [ -z "$out" ] || { echo "$out" >&2; fail "$prefix: systemd-analyze verify printed warnings"; }
  echo "verify-systemd: $prefix: units installed in $prefix/lib/systemd/system, ExecStart in $prefix/bin, systemd-analyze verify clean"
done
echo "verify-systemd: pass"
