# Sourced by the shell tests: starts a real digmapd on a free loopback port and stops it.
#   start_digmapd DIGMAPD TMPDIR [more digmapd flags]  -> sets digmapd_pid, digmapd_port,
#       digmapd_log (TMPDIR/digmapd.log); data in TMPDIR/data unless the flags say otherwise;
#       returns once the daemon wrote its port, fails after 30 s.
#   stop_digmapd                                       -> SIGTERM, then waits for it.
digmapd_pid= digmapd_port= digmapd_log=
start_digmapd() {
  local bin=$1 tmp=$2
  shift 2
  digmapd_log="$tmp/digmapd.log"
  rm -f "$tmp/port"
  "$bin" --listen 127.0.0.1:0 --data-dir "$tmp/data" --port-file "$tmp/port" "$@" \
    >"$digmapd_log" 2>&1 &
  digmapd_pid=$!
  for _ in $(seq 300); do
    [[ -s "$tmp/port" ]] && break
    kill -0 "$digmapd_pid" 2>/dev/null || break
    sleep 0.1
  done
  if [[ ! -s "$tmp/port" ]]; then
    echo "digmapd did not start:" >&2
    tail -20 "$digmapd_log" >&2
    return 1
  fi
  digmapd_port=$(cat "$tmp/port")
}
stop_digmapd() {
  [[ -n "$digmapd_pid" ]] || return 0
  kill "$digmapd_pid" 2>/dev/null && wait "$digmapd_pid" 2>/dev/null || true
  digmapd_pid=
}
