"""The Python half of `bridge/tests/lcm_interop.rs`: real LCM, lcm-gen's Python classes.

Usage: lcm_interop.py GEN_DIR LCM_DIR SAMPLES_JSON CHANNEL_PREFIX [TIMEOUT_S]

- GEN_DIR: where `lcm-gen -p` wrote the `semgeonav` package;
- LCM_DIR: the `.lcm` files (parsed here, independently of Rust, for the field types);
- SAMPLES_JSON: {"depth_image_t": {...}, ...}: serde_json of the Rust sample of each type
  (length members left out: they must equal the lengths of their arrays);
- CHANNEL_PREFIX: samples arrive on PREFIX_<type>; each decoded object is re-encoded and
  published on PREFIX_<type>_ECHO. A velocity_command_t with one fingerprint byte changed
  arrives on PREFIX_TAMPERED: lcm-gen's decoder must refuse it; its bytes are then sent back
  verbatim on PREFIX_TAMPERED_ECHO.

Prints "ready" once subscribed, one "ok ..." line per checked type, and exits when stdin
closes (the Rust side is done), 0 if every type arrived and matched, 1 otherwise (the
reasons on stderr). Gives up after TIMEOUT_S seconds (default 15).
"""

import importlib
import json
import os
import re
import select
import struct
import sys
import time

import lcm

INT_TYPES = {"int8_t", "int16_t", "int32_t", "int64_t"}


def parse_lcm(path):
    """(struct name, [(type, name, [dims])]) of one .lcm file; constants skipped."""
    with open(path, encoding="utf-8") as f:
        text = re.sub(r"//[^\n]*", "", f.read())
    m = re.search(r"struct\s+(\w+)\s*\{(.*)\}", text, re.S)
    name, body = m.group(1), m.group(2)
    members = []
    for decl in (d.strip() for d in body.split(";")):
        if not decl or decl.startswith("const"):
            continue
        mm = re.fullmatch(r"([\w.]+)\s+(\w+)\s*((?:\[\s*\w+\s*\]\s*)*)", decl, re.S)
        if mm is None:
            raise ValueError(f"{path}: cannot parse {decl!r}")
        dims = re.findall(r"\[\s*(\w+)\s*\]", mm.group(3))
        members.append((mm.group(1).split(".")[-1], mm.group(2), dims))
    return name, members


def f32(x):
    return struct.unpack(">f", struct.pack(">f", x))[0]


class Checker:
    def __init__(self, schemas):
        self.schemas = schemas

    def scalar(self, ty, got, want, path, errors):
        if ty in INT_TYPES:
            ok = type(got) is int and got == want
        elif ty == "double":
            # serde_json writes the shortest repr that round-trips; Python parses exactly.
            ok = isinstance(got, float) and got == float(want)
        elif ty == "float":
            ok = isinstance(got, float) and got == f32(float(want))
        elif ty == "boolean":
            ok = type(got) is bool and got == want
        elif ty == "string":
            ok = type(got) is str and got == want
        elif ty == "byte":
            ok = got == want
        elif ty in self.schemas:
            self.struct(ty, got, want, path, errors)
            return
        else:
            errors.append(f"{path}: unknown type {ty}")
            return
        if not ok:
            errors.append(f"{path} ({ty}): decoded {got!r}, expected {want!r}")

    def struct(self, ty, obj, expected, path, errors):
        members = self.schemas[ty]
        lengths = {d for _, _, dims in members for d in dims}
        stored = [n for _, n, _ in members if n not in lengths]
        if not isinstance(expected, dict) or set(expected) != set(stored):
            errors.append(
                f"{path}: JSON fields {sorted(expected) if isinstance(expected, dict) else expected!r}"
                f" are not the .lcm members {sorted(stored)}"
            )
            return
        if list(obj.__slots__) != [n for _, n, _ in members]:
            errors.append(f"{path}: generated slots {obj.__slots__} differ from the .lcm file")
            return
        for mty, name, dims in members:
            got = getattr(obj, name)
            where = f"{path}.{name}"
            if name in lengths:
                arrays = [n for _, n, d in members if d == [name]]
                want = {len(expected[a]) for a in arrays}
                if len(want) != 1 or type(got) is not int or got != want.pop():
                    errors.append(f"{where}: decoded {got!r}, arrays {arrays} have lengths {want}")
            elif dims:
                want = expected[name]
                if mty == "byte":
                    self.scalar("byte", got, bytes(want), where, errors)
                    continue
                if len(got) != len(want):
                    errors.append(f"{where}: {len(got)} elements, expected {len(want)}")
                    continue
                for i, (g, w) in enumerate(zip(got, want)):
                    self.scalar(mty, g, w, f"{where}[{i}]", errors)
            else:
                self.scalar(mty, got, expected[name], where, errors)


def main():
    gen_dir, lcm_dir, samples_path, prefix = sys.argv[1:5]
    timeout_s = float(sys.argv[5]) if len(sys.argv) > 5 else 15.0
    deadline = time.monotonic() + timeout_s

    schemas = {}
    for fname in sorted(os.listdir(lcm_dir)):
        if fname.endswith(".lcm"):
            name, members = parse_lcm(os.path.join(lcm_dir, fname))
            schemas[name] = members

    sys.path.insert(0, gen_dir)
    classes = {
        name: getattr(importlib.import_module(f"semgeonav.{name}"), name) for name in schemas
    }
    with open(samples_path, encoding="utf-8") as f:
        samples = json.load(f)
    if set(samples) != set(schemas):
        print(f"samples {sorted(samples)} != types {sorted(schemas)}", file=sys.stderr)
        return 1

    checker = Checker(schemas)
    lc = lcm.LCM()
    checked = set()
    errors = []
    tampered = []

    def on_sample(name):
        def handler(channel, data):
            try:
                obj = classes[name].decode(data)
            except Exception as e:  # noqa: BLE001 - any failure is a mismatch
                errors.append(f"{name}: lcm-gen's decoder refused the message: {e!r}")
                return
            errs = []
            checker.struct(name, obj, samples[name], name, errs)
            if errs:
                errors.extend(errs)
                return
            encoded = obj.encode()
            if encoded != bytes(data):
                errors.append(f"{name}: re-encoding changed the bytes")
            lc.publish(channel + "_ECHO", encoded)
            if name not in checked:
                checked.add(name)
                print(f"ok semgeonav.{name} ({len(schemas[name])} members)", flush=True)

        return handler

    def on_tampered(channel, data):
        try:
            classes["velocity_command_t"].decode(data)
        except ValueError:
            if not tampered:
                tampered.append(True)
                print("ok tampered fingerprint refused by lcm-gen's decoder", flush=True)
            lc.publish(channel + "_ECHO", bytes(data))
            return
        errors.append("tampered velocity_command_t was decoded by lcm-gen's decoder")

    for name in schemas:
        lc.subscribe(f"{prefix}_{name}", on_sample(name))
    lc.subscribe(f"{prefix}_TAMPERED", on_tampered)
    print("ready", flush=True)

    stdin_open = True
    while stdin_open and not errors:
        left = deadline - time.monotonic()
        if left <= 0:
            errors.append(f"timed out after {timeout_s} s")
            break
        readable, _, _ = select.select([lc.fileno(), sys.stdin], [], [], min(left, 0.2))
        if lc.fileno() in readable:
            lc.handle()
        if sys.stdin in readable and not os.read(sys.stdin.fileno(), 4096):
            stdin_open = False

    missing = sorted(set(schemas) - checked)
    if missing and not errors:
        errors.append(f"never received: {missing}")
    if not tampered and not errors:
        errors.append("never received the tampered message")
    for e in errors:
        print(f"MISMATCH {e}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
