#!/usr/bin/env python3
"""Checks the files of deploy/ with what is available offline (ctest runs each part as a test).

  deploy/check_deploy.py systemd BIN_DIR  systemd-analyze verify on the units, their /usr/local/bin
                                          binaries pointed at BIN_DIR's (verify checks they exist);
                                          any output (an unknown key, a bad value) is a failure;
                                          every --option of an ExecStart (and of the Kubernetes
                                          containers' args) is one its binary's --help names
  deploy/check_deploy.py kubernetes       parses deploy/kubernetes/*.yaml and checks what a cluster
                                          would refuse or silently get wrong: apiVersion/kind/name,
                                          selectors that match their pod labels, every ConfigMap,
                                          Secret, key and claim a pod names is defined, every $(VAR)
                                          in args is an env var of that container, probes name a
                                          declared port
  deploy/check_deploy.py nginx            nginx -t on deploy/nginx/patina.conf with its
                                          placeholders filled
Exit status 0 when clean; 1 with one line per finding otherwise.
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

import yaml

DEPLOY = pathlib.Path(__file__).resolve().parent


def check_systemd(bin_dir):
    findings = []
    analyze = shutil.which("systemd-analyze")
    if analyze is None:
        return ["systemd-analyze is not installed (Debian's systemd package)"]
    with tempfile.TemporaryDirectory() as tmp:
        units = sorted((DEPLOY / "systemd").glob("*.service"))
        if not units:
            return ["deploy/systemd has no units"]
        names = []
        for unit in units:
            text = unit.read_text().replace("/usr/local/bin/", str(pathlib.Path(bin_dir).resolve()) + "/")
            (pathlib.Path(tmp) / unit.name).write_text(text)
            # A template unit is verified as an instance.
            names.append(unit.name.replace("@.service", "@1.service"))
        run = subprocess.run([analyze, "verify", *names], cwd=tmp, capture_output=True, text=True)
        output = (run.stdout + run.stderr).strip()
        if run.returncode != 0 or output:
            findings += [f"systemd-analyze verify: {line}" for line in output.splitlines() or ["failed"]]
    return findings + check_program_options(bin_dir)


def help_text(binary):
    run = subprocess.run([binary, "--help"], capture_output=True, text=True)
    return run.stdout + run.stderr


def check_options(where, binary, options):
    """Every --option must appear in the usage that `binary --help` prints."""
    if not os.path.exists(binary):
        return [f"{where}: {binary} does not exist"]
    usage = set(re.findall(r"--[a-z][a-z0-9-]*", help_text(binary)))
    return [f"{where}: {binary} has no option {o}" for o in options if o not in usage]


def check_program_options(bin_dir):
    findings = []
    for unit in sorted((DEPLOY / "systemd").glob("*.service")):
        text = unit.read_text().replace("\\\n", " ")
        for line in text.splitlines():
            if line.startswith("ExecStart="):
                words = line[len("ExecStart="):].split()
                binary = os.path.join(bin_dir, os.path.basename(words[0]))
                findings += check_options(unit.name, binary, [w for w in words[1:] if w.startswith("--")])
    for file in sorted((DEPLOY / "kubernetes").glob("*.yaml")):
        for doc in yaml.safe_load_all(file.read_text()):
            pod = (doc or {}).get("spec", {}).get("template", {}).get("spec", {})
            for c in pod.get("containers", []):
                command = c.get("command", [])
                if not command:
                    findings.append(f"{file.name} container {c.get('name')}: no command")
                    continue
                binary = os.path.join(bin_dir, os.path.basename(command[0]))
                options = [a for a in command[1:] + c.get("args", []) if isinstance(a, str) and a.startswith("--")]
                findings += check_options(f"{file.name} container {c.get('name')}", binary, options)
    return findings


def env_names(container):
    names = {e["name"] for e in container.get("env", [])}
    return names


def check_kubernetes():
    findings = []
    docs = []
    for file in sorted((DEPLOY / "kubernetes").glob("*.yaml")):
        try:
            for doc in yaml.safe_load_all(file.read_text()):
                if doc is not None:
                    docs.append((file.name, doc))
        except yaml.YAMLError as e:
            findings.append(f"{file.name}: not YAML: {e}")
    if not docs:
        return findings + ["deploy/kubernetes has no manifests"]
    by_kind = {}
    for file, doc in docs:
        where = f"{file}: {doc.get('kind', '?')}/{doc.get('metadata', {}).get('name', '?')}"
        for field in ("apiVersion", "kind"):
            if not isinstance(doc.get(field), str):
                findings.append(f"{where}: {field} missing")
        if not isinstance(doc.get("metadata", {}).get("name"), str):
            findings.append(f"{where}: metadata.name missing")
        by_kind.setdefault(doc.get("kind"), {})[doc.get("metadata", {}).get("name")] = (where, doc)

    config_maps = {n: set(d.get("data", {})) for n, (_, d) in by_kind.get("ConfigMap", {}).items()}
    secrets = {n: set(d.get("stringData", {})) | set(d.get("data", {})) for n, (_, d) in by_kind.get("Secret", {}).items()}
    claims = set(by_kind.get("PersistentVolumeClaim", {}))
    pod_labels = []
    for name, (where, doc) in by_kind.get("Deployment", {}).items():
        spec = doc.get("spec", {})
        labels = spec.get("template", {}).get("metadata", {}).get("labels", {})
        pod_labels.append(labels)
        selector = spec.get("selector", {}).get("matchLabels", {})
        if not selector or any(labels.get(k) != v for k, v in selector.items()):
            findings.append(f"{where}: spec.selector.matchLabels {selector} does not match the pod labels {labels}")
        pod = spec.get("template", {}).get("spec", {})
        volumes = {v["name"]: v for v in pod.get("volumes", [])}
        for v in volumes.values():
            claim = v.get("persistentVolumeClaim", {}).get("claimName")
            if claim is not None and claim not in claims:
                findings.append(f"{where}: volume {v['name']} names an undefined claim {claim}")
        containers = pod.get("containers", [])
        if not containers:
            findings.append(f"{where}: no containers")
        for c in containers:
            cw = f"{where} container {c.get('name')}"
            if not c.get("image"):
                findings.append(f"{cw}: no image")
            defined = env_names(c)
            for source in c.get("envFrom", []):
                ref = source.get("configMapRef") or source.get("secretRef") or {}
                pool = config_maps if "configMapRef" in source else secrets
                if ref.get("name") not in pool:
                    findings.append(f"{cw}: envFrom names an undefined {ref.get('name')}")
                else:
                    defined |= pool[ref["name"]]
            for e in c.get("env", []):
                value_from = e.get("valueFrom", {})
                for kind, pool in (("configMapKeyRef", config_maps), ("secretKeyRef", secrets)):
                    ref = value_from.get(kind)
                    if ref is None:
                        continue
                    if ref.get("name") not in pool:
                        findings.append(f"{cw}: env {e['name']} names an undefined {kind} {ref.get('name')}")
                    elif ref.get("key") not in pool[ref["name"]]:
                        findings.append(f"{cw}: env {e['name']}: {ref['name']} has no key {ref.get('key')}")
            for arg in c.get("command", []) + c.get("args", []):
                if not isinstance(arg, str):
                    findings.append(f"{cw}: argument {arg!r} is not a string")
                    continue
                for var in re.findall(r"\$\(([A-Za-z0-9_]+)\)", arg):
                    if var not in defined:
                        findings.append(f"{cw}: $({var}) in its arguments is not an env var of the container")
            for m in c.get("volumeMounts", []):
                if m.get("name") not in volumes:
                    findings.append(f"{cw}: mounts an undefined volume {m.get('name')}")
            ports = {p.get("name") for p in c.get("ports", [])} | {p.get("containerPort") for p in c.get("ports", [])}
            for probe in ("readinessProbe", "livenessProbe", "startupProbe"):
                port = c.get(probe, {}).get("httpGet", {}).get("port")
                if port is not None and port not in ports:
                    findings.append(f"{cw}: {probe} names an undeclared port {port}")
    for name, (where, doc) in by_kind.get("Service", {}).items():
        selector = doc.get("spec", {}).get("selector", {})
        if not any(selector and all(labels.get(k) == v for k, v in selector.items()) for labels in pod_labels):
            findings.append(f"{where}: selector {selector} matches no Deployment's pods")
    return findings


def check_nginx():
    nginx = shutil.which("nginx") or "/usr/sbin/nginx"
    if not os.path.exists(nginx):
        return ["nginx is not installed (deploy/install-deps.sh)"]
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "tmp"))
        values = {
            "PATINA_NGINX_PREFIX": tmp,
            "PATINA_NGINX_USER": "root" if os.geteuid() == 0 else os.environ.get("USER", "nobody"),
            "PATINA_LISTEN": "127.0.0.1:8080",
            "PATINA_UPSTREAMS": "server 127.0.0.1:8081 max_fails=1 fail_timeout=10s;\n"
            "    server 127.0.0.1:8082 max_fails=1 fail_timeout=10s;",
            "PATINA_BLOB_ROOT": tmp,
            "PATINA_MAX_UPLOAD": "16g",
        }
        out = []
        for line in (DEPLOY / "nginx" / "patina.conf").read_text().splitlines():
            if not line.lstrip().startswith("#"):
                for name in re.findall(r"\$\{([A-Z0-9_]+)\}", line):
                    if name not in values:
                        return [f"deploy/nginx/patina.conf: unknown placeholder {name}"]
                    line = line.replace("${" + name + "}", values[name])
            out.append(line)
        conf = os.path.join(tmp, "nginx.conf")
        pathlib.Path(conf).write_text("\n".join(out) + "\n")
        run = subprocess.run([nginx, "-t", "-p", tmp, "-c", conf], capture_output=True, text=True)
        if run.returncode != 0:
            return [f"nginx -t: {line}" for line in (run.stdout + run.stderr).strip().splitlines()]
    return []


def main(argv):
    if len(argv) < 2 or argv[1] not in ("systemd", "kubernetes", "nginx") or (argv[1] == "systemd" and len(argv) < 3):
        print(__doc__, file=sys.stderr)
        return 2
    findings = {"systemd": lambda: check_systemd(argv[2]), "kubernetes": check_kubernetes, "nginx": check_nginx}[argv[1]]()
    for f in findings:
        print(f)
    print(f"check_deploy {argv[1]}: {'clean' if not findings else f'{len(findings)} finding(s)'}")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
