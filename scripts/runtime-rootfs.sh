#!/usr/bin/env bash
# The Dockerfile's runtime stage without Docker: a debian:12-slim-like root (debootstrap
# minbase, docs/man/locales excluded as the slim image does), scripts/install-deps.sh
# --runtime run inside it, the build installed to /opt/digmap with `cmake --install --strip`,
# and the digmap user; then digmapd runs there as that user with the installed config and
# answers the image's HEALTHCHECK command and an upload. Prints the root's size at each step.
# Needs root, debootstrap and the Debian mirror. Usage: scripts/runtime-rootfs.sh BUILD_DIR [ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: runtime-rootfs.sh BUILD_DIR [ROOT]}
root=${2:-/tmp/digmap-runtime-root}
mib() { du -sx --block-size=1M "$root" | cut -f1; }

rm -rf "$root"
debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian >"$root.log"
cat >"$root/etc/apt/sources.list" <<'EOF'
deb http://deb.debian.org/debian bookworm main
deb http://deb.debian.org/debian bookworm-updates main
deb http://deb.debian.org/debian-security bookworm-security main
EOF
printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
  'path-exclude /usr/share/man/*' 'path-exclude /usr/share/info/*' \
  'path-exclude /usr/share/locale/*' 'path-exclude /usr/share/groff/*' \
  'path-exclude /usr/share/lintian/*' >"$root/etc/dpkg/dpkg.cfg.d/slim"
(cd "$root" && find usr/share/doc -type f ! -name copyright -delete &&
  rm -rf usr/share/man/* usr/share/info/* usr/share/locale/* usr/share/groff/* usr/share/lintian/*)
chroot "$root" apt-get clean
rm -rf "$root"/var/lib/apt/lists/*
base=$(mib)

cp scripts/install-deps.sh "$root/tmp/"
chroot "$root" bash /tmp/install-deps.sh --runtime >>"$root.log" 2>&1
chroot "$root" apt-get clean
rm -rf "$root"/var/lib/apt/lists/* "$root/tmp/install-deps.sh"
with_packages=$(mib)

DESTDIR="$root" cmake --install "$build" --prefix /opt/digmap --strip >>"$root.log"
chroot "$root" useradd --system --no-create-home --home-dir /var/lib/digmap \
  --comment "digmap map server" --shell /usr/sbin/nologin digmap
chroot "$root" install -d -o digmap -g digmap -m 0750 /var/lib/digmap
installed=$(mib)
echo "root: base $base MiB; + runtime packages $with_packages MiB (+$((with_packages - base)));" \
  "+ /opt/digmap $installed MiB (+$((installed - with_packages)))"

mount -t proc proc "$root/proc"
daemon=
trap '[[ -n "$daemon" ]] && kill "$daemon" 2>/dev/null; wait; umount "$root/proc"' EXIT
chroot --userspec=digmap:digmap "$root" /opt/digmap/bin/digmapd \
  --config /opt/digmap/etc/digmap/digmapd.conf --listen 127.0.0.1:50071 >>"$root.log" 2>&1 &
daemon=$!
probe=(chroot "$root" /opt/digmap/bin/digmap --server 127.0.0.1:50071 --timeout 3)
for _ in $(seq 100); do "${probe[@]}" health >/dev/null 2>&1 && break; sleep 0.2; done
"${probe[@]}" health
"$build/clients/sim/digmap-sim" --out "$root/tmp/sim" --preset default --days 1 >/dev/null
"${probe[@]}" site create --name rootfs --origin 381000,3951000 --size-m 200,150
"${probe[@]}" upload --site 1 --file /tmp/sim/day_00.tif --time 2026-04-01 --no-progress
echo "runtime-rootfs: OK ($root; log $root.log)"
