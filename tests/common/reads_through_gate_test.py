#!/usr/bin/python3
"""Every file the product reads is opened by the input gate (src/common/input_file.cc) and read
from the descriptor it checked: no reader opens a file by name itself, where a FIFO or /dev/zero
put in place of a file it had checked would be read. Greps the library, the command, the plugins
and the Python module for the ways C++ and the libraries used open a file by name, and allows
each remaining use only where it reads an InputFile's stream or writes.

usage: reads_through_gate_test.py SOURCE_DIR
"""
import os
import re
import sys

FOLDERS = ["src", "include", "plugins", "python"]
GATE = "src/common/input_file.cc"
OPENS_BY_NAME = re.compile(
    r"std::ifstream|\bifstream\b|\bfopen\s*\(|\bfreopen\s*\(|YAML::LoadFile|ReadFileFromMemory|\.ReadFile\s*\(|->ReadFile\s*\(|"
    r"readBinary\s*\(|AbstractOcTree::read\s*\(|parseURDFFile|\bfile_size\s*\(|::open\s*\(|\bopenat\s*\(|\bmmap\s*\(|\bdlopen\s*\(")
# (file, the text of the line) allowed, and why.
ALLOWED = {
    ("src/environment/occupancy_map.cc", "tree->readBinary(in)"): "reads the InputStream over the gate's descriptor",
    ("src/environment/occupancy_map.cc", "AbstractOcTree::read(in)"): "reads the InputStream over the gate's descriptor",
    ("src/io/mesh_io.cc", "importer.ReadFile(path"): "assimp opens files only through MeshFileGate, which hands it the gate's descriptor",
    ("src/io/atomic_output.cc", "O_WRONLY | O_CREAT | O_EXCL"): "creates an output's temporary",
    ("src/server/message_auth.cc", "O_WRONLY | O_CREAT | O_EXCL"): "creates a new key file",
    ("src/distance/backend_registry.cc", "dlopen(canonical.c_str()"): "after the gate refused what is no regular file (a plugin is code: "
                                                                       "whoever can swap it can run code anyway)",
}


def main(source):
    found, used = [], set()
    for folder in FOLDERS:
        for root, dirs, files in os.walk(os.path.join(source, folder)):
            dirs[:] = [d for d in dirs if d not in ("__pycache__", "build")]
            for name in files:
                if not name.endswith((".cc", ".h", ".cpp", ".hpp", ".py")):
                    continue
                path = os.path.join(root, name)
                rel = os.path.relpath(path, source)
                if rel == GATE:
                    continue
                with open(path, encoding="utf-8", errors="replace") as f:
                    for number, line in enumerate(f, 1):
                        code = line.split("//", 1)[0]
                        if not OPENS_BY_NAME.search(code):
                            continue
                        allowed = [key for key in ALLOWED if key[0] == rel and key[1] in code]
                        if allowed:
                            used.update(allowed)
                            continue
                        found.append(f"{rel}:{number}: {line.strip()}")
    for line in found:
        print(f"opens a file by name outside the input gate: {line}")
    for key in sorted(set(ALLOWED) - used):
        print(f"allowed use no longer found (remove it from ALLOWED): {key[0]}: {key[1]}")
    return 1 if found or set(ALLOWED) - used else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
