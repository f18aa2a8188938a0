#!/bin/bash
# `cmake --install` to a temporary prefix, then the installed tree as an operator uses it:
# the config names the installed models, the systemd unit the installed binary and config;
# digmapd started with the installed config (data dir and port overridden: a temp dir and a
# free loopback port) answers the installed `digmap health` probe with exit 0, and the probe
# exits 1 when nothing answers. Where systemd's tools exist: systemd-analyze verifies the
# unit, and (as root) the sysusers.d / tmpfiles.d snippets are applied to a scratch root.
# Usage: install_test.sh SOURCE_DIR BUILD_DIR
set -eu
src=$1 build=$2
tmp=$(mktemp -d /tmp/digmap_install_test_XXXXXX)
source "$src/tests/lib/digmapd.sh"
trap 'stop_digmapd; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; [[ -f "$tmp/digmapd.log" ]] && tail -20 "$tmp/digmapd.log" >&2; exit 1; }

prefix="$tmp/prefix"
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" || { cat "$tmp/install.log"; fail "cmake --install"; }
for f in bin/digmapd bin/digmap share/digmap/default_model.dm \
  share/digmap/default_surface_model.dsm etc/digmap/digmapd.conf \
  lib/systemd/system/digmapd.service lib/sysusers.d/digmap.conf lib/tmpfiles.d/digmap.conf; do
  [[ -e "$prefix/$f" ]] || fail "not installed: $f"
done
conf="$prefix/etc/digmap/digmapd.conf"
grep -qx "default_model_file = $prefix/share/digmap/default_model.dm" "$conf" &&
  grep -qx "default_surface_model_file = $prefix/share/digmap/default_surface_model.dsm" "$conf" ||
  fail "config does not name the installed models: $(grep default_ "$conf")"
grep -qx "ExecStart=$prefix/bin/digmapd --config $conf" "$prefix/lib/systemd/system/digmapd.service" ||
  fail "unit ExecStart: $(grep ExecStart "$prefix/lib/systemd/system/digmapd.service")"

if command -v systemd-analyze >/dev/null; then
  systemd-analyze verify "$prefix/lib/systemd/system/digmapd.service" || fail "systemd-analyze verify"
  # The sandbox: exposure <= 3 ("OK"; --threshold is in tenths); measured 1.4.
  systemd-analyze security --offline=true --threshold=30 "$prefix/lib/systemd/system/digmapd.service" \
    >"$tmp/security.txt" 2>&1 || fail "systemd-analyze security: $(tail -3 "$tmp/security.txt")"
  grep -q "Overall exposure level for digmapd.service: [0-2]\.[0-9] OK" "$tmp/security.txt" ||
    fail "systemd-analyze security: $(tail -1 "$tmp/security.txt")"
fi

# The installed daemon with the installed config, outside the build tree.
cd "$tmp"
start_digmapd "$prefix/bin/digmapd" "$tmp" --config "$conf" --metrics-address 127.0.0.1:0 || fail "installed digmapd"
probe=("$prefix/bin/digmap" --server "127.0.0.1:$digmapd_port" --timeout 3)
ok=
for _ in $(seq 100); do "${probe[@]}" health >/dev/null 2>&1 && ok=1 && break; sleep 0.1; done
[[ -n "$ok" ]] || fail "health probe never succeeded"
[[ "$("${probe[@]}" health)" == "SERVING" ]] || fail "health output"
"${probe[@]}" info | grep -q "data dir $tmp/data" || fail "info: $("${probe[@]}" info)"
"${probe[@]}" site create --name installed --origin 0,0 --size-m 10,10 >/dev/null || fail "site create"
"${probe[@]}" model --site 1 | grep -qF "($prefix/share/digmap/default_model.dm)" ||
  fail "the daemon did not load the installed model: $("${probe[@]}" model --site 1)"
stop_digmapd
if "${probe[@]}" health >/dev/null 2>&1; then fail "health probe succeeded with no daemon"; fi

# sysusers.d / tmpfiles.d on a scratch root.
if [[ $(id -u) == 0 ]] && command -v systemd-sysusers >/dev/null &&
  command -v systemd-tmpfiles >/dev/null; then
  root="$tmp/root"
  mkdir -p "$root/etc"
  systemd-sysusers --root "$root" "$prefix/lib/sysusers.d/digmap.conf"
  grep -q "^digmap:x:[0-9]*:[0-9]*:digmap map server:/var/lib/digmap:/usr/sbin/nologin$" \
    "$root/etc/passwd" || fail "sysusers: $(cat "$root/etc/passwd")"
  systemd-tmpfiles --create --root "$root" "$prefix/lib/tmpfiles.d/digmap.conf"
  [[ "$(stat -c '%a %U' "$root/var/lib/digmap" 2>/dev/null || true)" == 750\ * ]] ||
    fail "tmpfiles: $(ls -ld "$root/var/lib/digmap")"
  echo "sysusers.d and tmpfiles.d snippets applied to a scratch root"
else
  echo "skipped the sysusers.d / tmpfiles.d check (needs root and systemd's tools)"
fi
echo "install_test: OK (prefix $prefix)"
