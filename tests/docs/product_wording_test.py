#!/usr/bin/python3
"""The product speaks of itself only: no words about how it was developed, and no files outside
the repository. Greps every text file of the product (README, docs, the sources and headers, the
Python module, the viewer, scenarios, models, configs, scripts, examples, benchmarks, fuzz targets,
build files, CI) and, with their own rule, the tests.

Refused everywhere:
  - issue references: "issue 27", "issue #27", "issues 3 and 4", and "#27" anywhere except after a
    scene family's name (a campaign member's label, e.g. "wall_gap #110");
  - names of files and folders outside the repository (CRANE.md, DESIGN.md, STYLE.md,
    seed-paper.txt, /work/...), and work-history phrases ("filed by", "work history", "the brief",
    "an earlier session", "agent");
  - "session" except in the server protocol's sense (the sender's session and its sequence, the
    session challenge, a WebDriver session in the browser test);
Refused in the product, not in tests:
  - "helper", and "../shared" or "shared/testdata": the third-party test files are the tests'
    business (tests/ finds them beside the source tree). The one exception is the fuzz targets'
    build file, whose CMake cache variable CRANEGUARD_TESTDATA_DIR defaults to that folder;
  - commit hashes outside docs/results.md and the campaign records: results, with their commit
    and date, belong in docs/results.md.

usage: product_wording_test.py SOURCE_DIR
"""
import os
import re
import sys

PRODUCT = ["README.md", "CMakeLists.txt", "CMakePresets.json", ".ci", "bench", "campaigns", "cmake", "configs", "docs",
           "examples", "fuzz", "include", "models", "plugins", "python", "scenarios", "scripts", "src", "viewer"]
TESTS = ["tests"]
BINARY = (".png", ".stl", ".dae", ".ply", ".pcd", ".bt", ".ot", ".obj", ".3d", ".deb", ".gz", ".so", ".a", ".o", ".pyc")
SKIP_DIRS = {"__pycache__", ".git", "build"}

ISSUE = re.compile(r"\bissues?\s*#?\s*\d+", re.I)
HASH_NUMBER = re.compile(r"#(\d+)\b")
OUTSIDE = re.compile(r"CRANE\.md|DESIGN\.md|STYLE\.md|seed-paper\.txt|/work/|\.\./\.\./shared", re.I)
HISTORY = re.compile(r"\bfiled by\b|\bwork[- ]?history\b|\bthe brief\b|\bagents?\b|\bworklog\b", re.I)
HISTORY_SESSION = re.compile(r"\b(earlier|previous|last|this|another|a|one|each|every) (work )?sessions?\b", re.I)
# Files of the server protocol, where "session" is one of its terms.
PROTOCOL_FILES = ("docs/protocol.md", "src/server/", "src/client/", "include/craneguard/server/", "include/craneguard/client/",
                  "src/c_api/", "include/craneguard/c_api.h", "fuzz/protocol_fuzzer.cc", "bench/server_bench.cc", "tests/server/",
                  "tests/rt/", "tests/c_api/", "tests/viewer/")
SESSION = re.compile(r"\bsessions?\b", re.I)
# The protocol's session: a line that speaks of it names the protocol's other terms too.
PROTOCOL_SESSION = re.compile(r"peer_?session|session challenge|stale_?session|\.session|session_|\bsequence|datagram|\bMAC"
                              r"|challenge|header|(server|client|sender|requester)'?s? (own )?session|\bits (own )?session"
                              r"|session (0|of|as|id|\d)|nonzero|protocol|restart|key id|WebDriver|/session|\"session\"|Session\b", re.I)
HELPER = re.compile(r"\bhelpers?\b", re.I)
TESTDATA = re.compile(r"\.\./shared|shared/testdata")
COMMIT = re.compile(r"\bcommit\s+`?(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b|`(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}`")


def text_files(source, tops):
    for top in tops:
        path = os.path.join(source, top)
        if os.path.isfile(path):
            yield top
            continue
        for root, dirs, files in os.walk(path):
            dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("corpus"))
            for f in sorted(files):
                rel = os.path.relpath(os.path.join(root, f), source)
                if rel.lower().endswith(BINARY):
                    continue
                yield rel


def family_names(source):
    d = os.path.join(source, "scenarios/families")
    return {os.path.splitext(f)[0] for f in os.listdir(d) if f.endswith(".yaml")} if os.path.isdir(d) else set()


def problems_in(rel, text, families, in_tests):
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        def add(what):
            found.append("%s:%d: %s: %s" % (rel, n, what, line.strip()[:160]))
        if ISSUE.search(line):
            add("an issue reference")
        for m in HASH_NUMBER.finditer(line):
            if line[max(0, m.start() - 1):m.start()] == "&":
                continue  # an XML character reference
            before = line[:m.start()].rstrip("` ")
            word = re.search(r"[\w.-]+$", before)
            colour = rel.endswith((".js", ".html", ".css", ".py")) and len(m.group(1)) in (3, 6, 8)
            if not colour and not (word and word.group(0) in families and before.endswith(word.group(0))):
                add("'#N' outside a campaign member's label")
        if OUTSIDE.search(line):
            add("a file outside the repository")
        protocol = rel.startswith(PROTOCOL_FILES) or bool(PROTOCOL_SESSION.search(line))
        if HISTORY.search(line) or (HISTORY_SESSION.search(line) and not protocol):
            add("a work-history phrase")
        if SESSION.search(line) and not protocol:
            add("'session' outside the protocol's sense")
        if in_tests:
            continue
        if HELPER.search(line):
            add("'helper'")
        if TESTDATA.search(line) and rel != "fuzz/CMakeLists.txt":
            add("the third-party test folder (only the tests and fuzz/CMakeLists.txt's CRANEGUARD_TESTDATA_DIR name it)")
        if COMMIT.search(line) and rel != "docs/results.md" and not rel.startswith("campaigns/"):
            add("a commit hash outside docs/results.md")
    return found


def main():
    source = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    families = family_names(source)
    if not families:
        print("FAIL: no scene families found under %s/scenarios/families" % source)
        return 1
    problems, files = [], 0
    for in_tests, tops in ((False, PRODUCT), (True, TESTS)):
        for rel in text_files(source, tops):
            if rel == "tests/docs/product_wording_test.py":
                continue  # this file names what it refuses
            try:
                with open(os.path.join(source, rel), encoding="utf-8") as f:
                    text = f.read()
            except (UnicodeDecodeError, OSError):
                continue  # not text
            files += 1
            problems += problems_in(rel, text, families, in_tests)
    # The rules themselves must catch what they are for.
    probe = problems_in("docs/x.md", "see issue 27\nas in #27\nfrom ../shared/CRANE.md\nfiled by a session\na helper\n"
                        "commit 1ec49a9\n", families, False)
    if len(probe) < 6:
        print("FAIL: the rules missed a probe line:\n  " + "\n  ".join(probe))
        return 1
    if problems_in("docs/protocol.md", "the sender's session and sequence\nwall_gap #110\n", families, False):
        print("FAIL: the rules refuse the protocol's session or a campaign member's label")
        return 1
    print("%d text files checked" % files)
    if problems:
        print("FAIL: %d lines speak of how the product was made, or of files outside it:" % len(problems))
        for p in problems:
            print("  " + p)
        return 1
    print("ok: the product speaks of itself only")
    return 0


if __name__ == "__main__":
    sys.exit(main())
