#!/usr/bin/python3
"""The library's floors hold: no include from a floor to a higher one or across one floor.

Reads the floors and the arrows still allowed by name from docs/architecture.md, then every
#include of the product's C and C++ files (src/, include/, plugins/, python/, bench/, fuzz/,
examples/), resolved to a file of the tree as the compiler would find it (beside the including
file, then include/, then src/). Fails, naming the file and the header, on:
  - an include of a folder on a higher floor, or of another folder on the same floor, that the
    table of arrows does not list;
  - a row of that table that no longer matches an include (the arrow is gone: remove the row);
  - an installed header (include/) that includes a header that is not installed;
  - an include of FCL outside plugins/fcl (the core never sees it).

usage: layering_test.py SOURCE_DIR
"""
import os
import re
import sys

TOPS = ["src", "include", "plugins", "python", "bench", "fuzz", "examples"]
SOURCE_ENDINGS = (".h", ".hpp", ".c", ".cc", ".cpp")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)
FLOOR_ROW = re.compile(r"^\|\s*(\d+)\s*\|\s*([a-z_, ]+?)\s*\|\s*$")
ARROW_ROW = re.compile(r"^\|\s*((?:src|include|plugins|python|bench|fuzz|examples)/[^ |]+)\s*\|\s*([^ |]+)\s*\|")


def folder_of(path):
    """The module a file belongs to: src/<f>/..., include/craneguard/<f>/..., or its top folder."""
    parts = path.split("/")
    if parts[0] == "src" and len(parts) > 2:
        return parts[1]
    if parts[0] == "include" and len(parts) >= 3 and parts[1] == "craneguard":
        return parts[2] if len(parts) > 3 else os.path.splitext(parts[2])[0]
    return parts[0]


def read_architecture(source):
    floors, arrows = {}, set()
    with open(os.path.join(source, "docs", "architecture.md"), encoding="utf-8") as f:
        for line in f:
            m = FLOOR_ROW.match(line)
            if m:
                for name in m.group(2).split(","):
                    floors[name.strip()] = int(m.group(1))
                continue
            m = ARROW_ROW.match(line)
            if m:
                arrows.add((m.group(1), m.group(2)))
    return floors, arrows


def product_files(source):
    for top in TOPS:
        for root, dirs, files in os.walk(os.path.join(source, top)):
            dirs[:] = sorted(d for d in dirs if d not in ("build", "__pycache__") and not d.startswith("corpus"))
            for name in sorted(files):
                if name.endswith(SOURCE_ENDINGS):
                    yield os.path.relpath(os.path.join(root, name), source)


def resolve(source, including, header, quoted):
    bases = ([os.path.dirname(including)] if quoted else []) + ["include", "src"]
    for base in bases:
        candidate = os.path.normpath(os.path.join(base, header))
        if not candidate.startswith("..") and os.path.isfile(os.path.join(source, candidate)):
            return candidate
    return None


def main(source):
    floors, allowed = read_architecture(source)
    problems = []
    if len(floors) < 10:
        problems.append(f"docs/architecture.md: the floor table lists {len(floors)} folders; expected every module")
    seen_arrows = set()
    modules = {folder_of(p) for p in product_files(source)}
    for module in sorted(modules - set(floors)):
        problems.append(f"{module}: a folder with C++ files that docs/architecture.md gives no floor")
    for path in product_files(source):
        with open(os.path.join(source, path), encoding="utf-8", errors="replace") as f:
            text = f.read()
        here = folder_of(path)
        for m in INCLUDE.finditer(text):
            header = m.group(2)
            if header.startswith("fcl/") and not path.startswith("plugins/fcl/"):
                problems.append(f"{path}: includes <{header}>; only plugins/fcl may use FCL")
            target = resolve(source, path, header, m.group(1) == '"')
            if target is None:
                continue  # a system or third-party header
            if path.startswith("include/") and not target.startswith("include/"):
                problems.append(f"{path}: an installed header includes {target}, which is not installed")
            there = folder_of(target)
            if there == here or here not in floors or there not in floors:
                continue
            if floors[there] < floors[here]:
                continue
            if (path, target) in allowed:
                seen_arrows.add((path, target))
                continue
            way = "a higher floor" if floors[there] > floors[here] else "another folder on its own floor"
            problems.append(f"{path} (floor {floors[here]}, {here}): includes {target} (floor {floors[there]}, {there}), "
                            f"{way}; move the code down or list the arrow in docs/architecture.md")
    for path, target in sorted(allowed - seen_arrows):
        problems.append(f"docs/architecture.md: the arrow {path} -> {target} is gone; remove its row")
    for p in problems:
        print(p)
    print(f"{len(problems)} problem(s); floors of {len(floors)} folders, {len(seen_arrows)} listed arrow(s) still present")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
