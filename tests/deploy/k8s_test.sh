#!/bin/bash
# deploy/k8s/digmapd.yaml as a cluster would read it: the objects and their wiring (ports,
# probes, volume, limits, non-root user = the image's), and the ConfigMap's digmapd.conf
# run by the real daemon (loopback port and temp data dir overridden), which must start,
# answer the health probe and serve /metrics.
# Usage: k8s_test.sh SOURCE_DIR DIGMAPD DIGMAP
set -eu
src=$1 digmapd=$2 cli_bin=$3
tmp=$(mktemp -d /tmp/digmap_k8s_test_XXXXXX)
source "$src/tests/lib/digmapd.sh"
trap 'stop_digmapd; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; [[ -f "$tmp/digmapd.log" ]] && tail -20 "$tmp/digmapd.log" >&2; exit 1; }

/usr/bin/python3 - "$src/deploy/k8s/digmapd.yaml" "$src/Dockerfile" "$tmp/digmapd.conf" <<'PY' ||
import re, sys
import yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
by_kind = {d["kind"]: d for d in docs}
assert set(by_kind) == {"ConfigMap", "Service", "StatefulSet"}, list(by_kind)
conf_text = by_kind["ConfigMap"]["data"]["digmapd.conf"]
conf = dict(l.split("=", 1) for l in conf_text.splitlines()
            if "=" in l and not l.lstrip().startswith("#"))
conf = {k.strip(): v.strip() for k, v in conf.items()}
open(sys.argv[3], "w").write(conf_text)
sts = by_kind["StatefulSet"]["spec"]
pod = sts["template"]["spec"]
(c,) = pod["containers"]
ports = {p["name"]: p["containerPort"] for p in c["ports"]}
assert ports["grpc"] == int(conf["listen_address"].rsplit(":", 1)[1]), (ports, conf)
assert ports["metrics"] == int(conf["metrics_address"].rsplit(":", 1)[1]), (ports, conf)
for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
    assert c[probe]["grpc"]["port"] == ports["grpc"], probe
svc = by_kind["Service"]["spec"]
assert svc["clusterIP"] == "None" and sts["serviceName"] == by_kind["Service"]["metadata"]["name"]
assert {p["targetPort"] for p in svc["ports"]} == set(ports), svc["ports"]
assert svc["selector"] == sts["selector"]["matchLabels"] == sts["template"]["metadata"]["labels"]
# The data volume is the config's data dir, one claim per replica, never shared.
mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
(claim,) = sts["volumeClaimTemplates"]
assert mounts[claim["metadata"]["name"]] == conf["data_dir"], (mounts, conf["data_dir"])
assert claim["spec"]["accessModes"] == ["ReadWriteOnce"]
assert c["command"][-1] == mounts["config"] + "/digmapd.conf", c["command"]
for k in ("cpu", "memory"):
    assert c["resources"]["limits"][k] and c["resources"]["requests"][k], k
assert c["securityContext"]["readOnlyRootFilesystem"] and not c["securityContext"]["allowPrivilegeEscalation"]
assert c["securityContext"]["capabilities"]["drop"] == ["ALL"]
uid = re.search(r"useradd [^\n]*--uid (\d+)", open(sys.argv[2]).read()).group(1)
assert pod["securityContext"]["runAsNonRoot"] and pod["securityContext"]["runAsUser"] == int(uid)
assert pod["terminationGracePeriodSeconds"] * 1000 > int(conf["shutdown_grace_ms"])
# digmapd refuses plaintext on a non-loopback address unless told the network is trusted.
host = conf["listen_address"].rsplit(":", 1)[0]
if host not in ("127.0.0.1", "localhost", "[::1]") and not conf.get("tls_cert"):
    assert conf.get("trusted_network") == "true", "plaintext on the pod network needs trusted_network"
print("k8s manifest: objects and wiring consistent")
PY
  fail "manifest"

# The ConfigMap's config runs (its listen address, data dir and metrics port overridden).
start_digmapd "$digmapd" "$tmp" --config "$tmp/digmapd.conf" --metrics-address 127.0.0.1:0 ||
  fail "digmapd with the ConfigMap's config"
ok=
for _ in $(seq 100); do
  "$cli_bin" --server "127.0.0.1:$digmapd_port" --timeout 3 health >/dev/null 2>&1 && ok=1 && break
  sleep 0.1
done
[[ -n "$ok" ]] || fail "health probe"
grep -q "metrics on http://127.0.0.1:[0-9]*/metrics" "$tmp/digmapd.log" || fail "no metrics endpoint"
echo "k8s_test: OK"
