#!/usr/bin/env python3
"""Inventory of the Modelica-Compliance suite.

Walks the suite (default ``$CAUSA_COMPLIANCE``; either the directory that
contains ``ModelicaCompliance/`` or ``ModelicaCompliance/`` itself) and lists
every test model, i.e. every class carrying a
``__ModelicaAssociation(TestCase(shouldPass = ..., section = {...}))``
annotation.  ``Template.mo`` (the empty template for new tests) is skipped.

For each test it records the qualified model name, shouldPass, the MLS
sections, the Documentation info text, and for ``shouldPass = false`` tests
whether the documented reason for rejection is a *syntax* error, i.e. the
text is not derivable from the grammar of MLS Appendix A or violates the
lexical rules of MLS chapter 2 -- the kind of error a parser alone must
report.  Everything else (name lookup, typing, restrictions stated in prose,
balancing, ...) is a semantic rejection.

The classification is decided per test: a section in chapter 2 / Appendix A
or a syntax word in the info text ("syntax", "parse", "grammar", "lexical",
"keyword", "identifier", "token", ...) makes a test a *candidate*; every
candidate and every other shouldPass=false test was then read by hand and the
verdicts are recorded in ``SYNTAX_ERRORS`` (with the reason) and
``NOT_SYNTAX`` (candidates rejected for semantic reasons) below.  The script
complains if the suite contains a shouldPass=false candidate that neither
table mentions (warning on stderr, exit status 3), so a changed suite is
noticed instead of silently mislabelled.

Usage:
    python3 bench/compliance_inventory.py [ROOT] [--json OUT] [--list]
            [--candidates] [--rumoca [--rumoca-json OUT]]

``--rumoca`` additionally times ``rumoca.validate_source`` on every test file
(one thread) and reports, per shouldPass class, how many files rumoca flags
with a syntax error, plus the agreement with the syntax_error labels.
"""

from __future__ import annotations

import argparse
import html
import json
import os
import re
import sys
import time
from pathlib import Path

# --------------------------------------------------------------------------
# Hand-checked verdicts for shouldPass=false tests (key: path relative to the
# ModelicaCompliance directory).
# --------------------------------------------------------------------------

# Review result (suite as shipped with the Modelica-Compliance checkout used for
# Causa, 432 shouldPass=false tests): every shouldPass=false test was read in
# full and each one is derivable from the MLS Appendix A grammar and lexically
# valid; all of them are rejected for semantic reasons (lookup, typing,
# restrictions stated in prose, balancing, run-time asserts, ...).  None of
# them has a chapter-2 or Appendix-A section.  So this table is empty on
# purpose; add a test here only if its documented reason is a syntax error.
SYNTAX_ERRORS: dict[str, str] = {
}

# shouldPass=false tests whose section/info text looks syntax-related but which
# are syntactically valid (checked by hand).
NOT_SYNTAX: dict[str, str] = {
    "Arrays/Operations/Arithmetic/ArrayEWExponentiationIncorrect.mo":
        "parses: `12.^[1,2;3,4]` lexes as `12.` `^` `[...]` (maximal munch), i.e. "
        "scalar ^ matrix, a type error (10.6.7); the lexer must not produce `.^` here",
    "Classes/Enumeration/EnumAttributeScope.mo":
        "unqualified literal `one` in the start modifier of an enumeration "
        "component: lookup error (4.8.5)",
    "Classes/Enumeration/EnumDuplicateLiteral.mo":
        "duplicate literal `two` in enumeration(...): semantic (4.8.5.1)",
    "Classes/Enumeration/EnumFixedAsLiteral.mo":
        "attribute name `fixed` used as enumeration literal; the grammar accepts any "
        "IDENT, the restriction is semantic (4.8.5.1)",
    "Classes/Enumeration/EnumMaxAsLiteral.mo":
        "attribute name `max` used as enumeration literal; the grammar accepts any "
        "IDENT, the restriction is semantic (4.8.5.1)",
    "Classes/Enumeration/EnumMinAsLiteral.mo":
        "attribute name `min` used as enumeration literal; the grammar accepts any "
        "IDENT, the restriction is semantic (4.8.5.1)",
    "Classes/Enumeration/EnumQuantityAsLiteral.mo":
        "attribute name `quantity` used as enumeration literal; the grammar accepts "
        "any IDENT, the restriction is semantic (4.8.5.1)",
    "Classes/Enumeration/EnumStartAsLiteral.mo":
        "attribute name `start` used as enumeration literal; the grammar accepts any "
        "IDENT, the restriction is semantic (4.8.5.1)",
    "Classes/Enumeration/EnumScope.mo":
        "enumeration literal `three` used unqualified outside its type: lookup error (4.8.5)",
    "Functions/External/CMappingWrong1.mo":
        "external \"C\" function `dincr` is not defined by the Include code: "
        "C compile/link-time error (12.9)",
    "Functions/Restrictions/FunctionProtectedArguments.mo":
        "input/output prefixes on protected function elements: semantic restriction (12.2)",
    "Functions/Restrictions/FunctionPublicElements.mo":
        "public function element without input/output prefix: semantic restriction (12.2)",
}

SYNTAX_WORDS = re.compile(
    r"syntax|syntactic|pars(e|er|ing)|grammar|lexical|keyword|reserved|identifier|"
    r"token|quoted|escape|comment|literal|unicode|utf|bom|whitespace|spelling|"
    r"not allowed to (write|use)|is not valid modelica",
    re.IGNORECASE,
)

CLASS_KW = {
    "class", "model", "record", "block", "connector", "type", "package",
    "function", "operator",
}
PREFIX_KW = {"encapsulated", "partial", "final", "expandable", "pure", "impure",
             "redeclare", "replaceable", "inner", "outer"}

TOKEN_RE = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<lc>//[^\n]*)
  | (?P<bc>/\*.*?\*/)
  | (?P<str>"(?:[^"\\]|\\.)*")
  | (?P<qid>'(?:[^'\\]|\\.)*')
  | (?P<id>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<num>[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)
  | (?P<op>.)
    """,
    re.VERBOSE | re.DOTALL,
)


def tokens(text: str):
    """Crude Modelica tokenizer: yields (kind, text, offset), no comments/whitespace."""
    pos = 0
    n = len(text)
    while pos < n:
        m = TOKEN_RE.match(text, pos)
        if m is None:  # unterminated string/comment: give up on the rest
            return
        kind = m.lastgroup
        if kind not in ("ws", "lc", "bc"):
            yield kind, m.group(), m.start()
        pos = m.end()


def modelica_string(s: str) -> str:
    """Decode a Modelica string literal including its quotes."""
    body = s[1:-1]
    return re.sub(r"\\(.)", lambda m: {"n": "\n", "t": "\t"}.get(m.group(1), m.group(1)), body)


def html_to_text(s: str) -> str:
    s = re.sub(r"<[^>]*>", " ", s)
    s = html.unescape(s)
    return re.sub(r"\s+", " ", s).strip()


def analyse_file(text: str):
    """Return (within, top_class_name, test_annotation_dict or None)."""
    toks = list(tokens(text))
    within = ""
    i = 0
    if toks and toks[0][1] == "within":
        j = 1
        parts = []
        while j < len(toks) and toks[j][1] != ";":
            parts.append(toks[j][1])
            j += 1
        within = "".join(parts)
        i = j + 1
    # Top-level class name: first identifier after the class keyword(s).
    top = None
    j = i
    while j < len(toks):
        t = toks[j][1]
        if t in PREFIX_KW:
            j += 1
            continue
        if t in CLASS_KW:
            j += 1
            while j < len(toks) and toks[j][1] in CLASS_KW | {"record", "function"}:
                j += 1
            if j < len(toks) and toks[j][0] in ("id", "qid"):
                top = toks[j][1]
            break
        j += 1
    # TestCase annotation.
    ann = None
    for k, (kind, t, off) in enumerate(toks):
        if t == "TestCase" and k + 1 < len(toks) and toks[k + 1][1] == "(":
            ann = {"offset": off, "shouldPass": None, "sections": []}
            depth = 0
            m = k + 1
            while m < len(toks):
                tt = toks[m][1]
                if tt == "(":
                    depth += 1
                elif tt == ")":
                    depth -= 1
                    if depth == 0:
                        break
                elif depth == 1 and tt == "shouldPass" and toks[m + 1][1] == "=":
                    ann["shouldPass"] = {"true": True, "false": False}.get(toks[m + 2][1])
                elif depth == 1 and tt == "section" and toks[m + 1][1] == "=":
                    q = m + 2
                    if toks[q][1] == "{":
                        q += 1
                        while toks[q][1] != "}":
                            if toks[q][0] == "str":
                                ann["sections"].append(modelica_string(toks[q][1]))
                            q += 1
                    elif toks[q][0] == "str":
                        ann["sections"].append(modelica_string(toks[q][1]))
                m += 1
            break
    info = ""
    for k, (kind, t, off) in enumerate(toks):
        if t == "info" and k + 2 < len(toks) and toks[k + 1][1] == "=":
            # info = "..." possibly concatenated with +
            q = k + 2
            chunks = []
            while q < len(toks) and toks[q][0] == "str":
                chunks.append(modelica_string(toks[q][1]))
                if q + 1 < len(toks) and toks[q + 1][1] == "+":
                    q += 2
                else:
                    break
            info = "".join(chunks)
            break
    # Path of the (long) class definitions enclosing the annotation.
    owner = class_path_at(toks, ann["offset"]) if ann is not None else []
    return within, top, ann, owner, info


def class_path_at(toks, offset: int) -> list[str]:
    """Names of the long class definitions open at ``offset`` (outermost first)."""
    stack: list[str] = []
    k = 0
    n = len(toks)
    while k < n and toks[k][2] < offset:
        t = toks[k][1]
        if t == "end":
            # `end if/for/when/while;` closes no class; `end Name;` does.
            if k + 1 < n and toks[k + 1][0] in ("id", "qid") and toks[k + 1][1] not in (
                    "if", "for", "when", "while") and stack:
                stack.pop()
            k += 2
            continue
        if t in CLASS_KW and not (k > 0 and toks[k - 1][1] == "end"):
            j = k + 1
            while j < n and toks[j][1] in CLASS_KW:  # operator record / operator function
                j += 1
            class_extends = j < n and toks[j][1] == "extends"  # `model extends B(...) ...`
            if class_extends:
                j += 1
            if j < n and toks[j][0] in ("id", "qid") and toks[j][1] not in CLASS_KW:
                nxt = toks[j + 1][1] if j + 1 < n else ""
                # Short class definitions (`= ...`) open no scope, nor does a
                # function partial application `function f(a = 1)` in an expression.
                if nxt != "=" and (nxt != "(" or class_extends):
                    stack.append(toks[j][1])
                k = j + 1
                continue
        k += 1
    return stack


def is_candidate(rec: dict) -> bool:
    if any(s == "2" or s.startswith("2.") or s.upper().startswith("A") for s in rec["sections"]):
        return True
    return bool(SYNTAX_WORDS.search(rec["info_text"]))


def find_suite(root: Path) -> Path:
    if (root / "ModelicaCompliance" / "package.mo").is_file():
        return root / "ModelicaCompliance"
    if (root / "package.mo").is_file() and root.name == "ModelicaCompliance":
        return root
    sys.exit(f"error: no ModelicaCompliance package under {root}")


def inventory(suite: Path) -> list[dict]:
    recs = []
    for p in sorted(suite.rglob("*.mo")):
        rel = p.relative_to(suite).as_posix()
        if rel == "Template.mo":
            continue
        text = p.read_bytes().decode("utf-8-sig")
        within, top, ann, owner, info = analyse_file(text)
        if ann is None:
            continue
        # The test class is normally the file's top class; a few tests nest it in
        # an auxiliary package (e.g. to keep a quoted identifier out of the file
        # name), then the annotation's owner is a class inside the top class.
        if not owner or owner[0] != top:
            print(f"warning: {rel}: cannot place TestCase (top {top!r}, path {owner!r})",
                  file=sys.stderr)
            owner = [top]
        qual = ".".join(owner)
        model = f"{within}.{qual}" if within else qual
        info_text = html_to_text(info)
        recs.append({
            "path": rel,
            "model": model,
            "shouldPass": ann["shouldPass"],
            "sections": ann["sections"],
            "info_text": info_text,
        })
    return recs


def classify(recs: list[dict]) -> list[str]:
    """Label shouldPass=false tests; return unreviewed syntax candidates."""
    seen = set()
    missing = []
    for r in recs:
        r["syntax_error"] = False
        r["reason"] = ""
        if r["shouldPass"] is not False:
            continue
        path = r["path"]
        if path in SYNTAX_ERRORS:
            r["syntax_error"] = True
            r["reason"] = SYNTAX_ERRORS[path]
            seen.add(path)
        elif path in NOT_SYNTAX:
            r["reason"] = NOT_SYNTAX[path]
            seen.add(path)
        else:
            r["reason"] = r["info_text"]
            if is_candidate(r):
                missing.append(path)
    stale = (set(SYNTAX_ERRORS) | set(NOT_SYNTAX)) - seen
    if stale:
        print("warning: verdict tables name tests not found as shouldPass=false:",
              *sorted(stale), sep="\n  ", file=sys.stderr)
    if missing:
        print("warning: unreviewed syntax candidates (add to SYNTAX_ERRORS or NOT_SYNTAX):",
              *missing, sep="\n  ", file=sys.stderr)
    return missing


def diag_headline(msg: str) -> str:
    """The headline of a miette-rendered rumoca message (the wrapped "×" text)."""
    lines = msg.splitlines()
    for i, line in enumerate(lines):
        s = line.strip()
        if s.startswith("×"):
            parts = [s.lstrip("× ").strip()]
            for cont in lines[i + 1:]:
                c = cont.strip()
                if c.startswith("│ ") and len(c) > 2 and not c[2:].lstrip()[:1] in ("", "·"):
                    parts.append(c[2:].strip())  # wrapped continuation of the headline
                else:
                    break
            return " ".join(parts)
    return msg.strip().splitlines()[0] if msg.strip() else ""


def run_rumoca(suite: Path, recs: list[dict]) -> dict:
    import rumoca

    texts = []
    total = 0
    for r in recs:
        raw = (suite / r["path"]).read_bytes()
        total += len(raw)
        texts.append((r, raw.decode("utf-8-sig")))
    rumoca.validate_source("model W Real x; end W;", filename="W.mo")
    wall = 0.0
    per_class = {True: [0, 0, 0.0], False: [0, 0, 0.0]}  # files, bytes, seconds
    for r, text in texts:
        t0 = time.perf_counter()
        diags = rumoca.validate_source(text, filename=r["path"])
        dt = time.perf_counter() - t0
        wall += dt
        pc = per_class[bool(r["shouldPass"])]
        pc[0] += 1
        pc[1] += len(text.encode("utf-8"))
        pc[2] += dt
        errs = [d for d in diags if str(d.level).lower() == "error"]
        r["rumoca_syntax_error"] = bool(errs)
        if errs:
            r["rumoca_message"] = diag_headline(errs[0].message)

    def count(pred):
        return sum(1 for r in recs if pred(r))

    out = {
        "rumoca_version": rumoca.version(),
        "files": len(recs),
        "bytes": total,
        "seconds": round(wall, 4),
        "mb_per_s": round(total / 1e6 / wall, 3) if wall else None,
        "per_class": {
            ("shouldPass_true" if k else "shouldPass_false"): {
                "files": v[0], "bytes": v[1], "seconds": round(v[2], 4),
                "mb_per_s": round(v[1] / 1e6 / v[2], 3) if v[2] else None}
            for k, v in per_class.items()
        },
        "shouldPass_true": count(lambda r: r["shouldPass"] is True),
        "shouldPass_true_rumoca_error": count(lambda r: r["shouldPass"] is True and r["rumoca_syntax_error"]),
        "shouldPass_false": count(lambda r: r["shouldPass"] is False),
        "shouldPass_false_rumoca_error": count(lambda r: r["shouldPass"] is False and r["rumoca_syntax_error"]),
        "syntax_error_cases": count(lambda r: r["syntax_error"]),
        "syntax_error_cases_rumoca_error": count(lambda r: r["syntax_error"] and r["rumoca_syntax_error"]),
        "nonsyntax_false_rumoca_error": count(
            lambda r: r["shouldPass"] is False and not r["syntax_error"] and r["rumoca_syntax_error"]),
        "true_with_rumoca_error": sorted(
            (r["path"], r.get("rumoca_message", "")) for r in recs
            if r["shouldPass"] is True and r["rumoca_syntax_error"]),
        "syntax_cases_missed_by_rumoca": sorted(
            r["path"] for r in recs if r["syntax_error"] and not r["rumoca_syntax_error"]),
        "nonsyntax_false_with_rumoca_error": sorted(
            (r["path"], r.get("rumoca_message", "")) for r in recs
            if r["shouldPass"] is False and not r["syntax_error"] and r["rumoca_syntax_error"]),
    }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", nargs="?", default=os.environ.get("CAUSA_COMPLIANCE"),
                    help="compliance root (default: $CAUSA_COMPLIANCE)")
    ap.add_argument("--json", metavar="OUT", help="write per-test records as JSON to OUT")
    ap.add_argument("--list", action="store_true", help="print every test record")
    ap.add_argument("--candidates", action="store_true",
                    help="print shouldPass=false tests that look syntax-related (review aid)")
    ap.add_argument("--rumoca", action="store_true",
                    help="also run rumoca.validate_source over every test file")
    ap.add_argument("--rumoca-json", metavar="OUT", help="write the rumoca summary to OUT")
    args = ap.parse_args()
    if not args.root:
        ap.error("no compliance root given and $CAUSA_COMPLIANCE is unset")

    suite = find_suite(Path(args.root).resolve())
    recs = inventory(suite)
    unreviewed = classify(recs)

    if args.list:
        for r in recs:
            sp = {True: "true ", False: "false", None: "?    "}[r["shouldPass"]]
            tag = " SYNTAX" if r["syntax_error"] else ""
            print(f"{sp} {r['path']} {r['model']} {r['sections']}{tag}\n      {r['info_text']}")
    if args.candidates:
        for r in recs:
            if r["shouldPass"] is False and is_candidate(r):
                print(f"{r['path']} {r['sections']}\n      {r['info_text']}")

    n_true = sum(1 for r in recs if r["shouldPass"] is True)
    n_false = sum(1 for r in recs if r["shouldPass"] is False)
    n_syn = sum(1 for r in recs if r["syntax_error"])
    print(f"tests:                 {len(recs)}")
    print(f"shouldPass=true:       {n_true}")
    print(f"shouldPass=false:      {n_false}")
    print(f"  syntax errors:       {n_syn}")
    print(f"  semantic errors:     {n_false - n_syn}")
    for r in recs:
        if r["syntax_error"]:
            print(f"    {r['path']}: {r['reason']}")

    summary = None
    if args.rumoca:
        summary = run_rumoca(suite, recs)
        print(f"rumoca {summary['rumoca_version']}: {summary['files']} files, "
              f"{summary['bytes'] / 1e6:.3f} MB, {summary['seconds']:.3f} s, "
              f"{summary['mb_per_s']} MB/s")
        for name, v in summary["per_class"].items():
            print(f"  {name}: {v['files']} files, {v['bytes'] / 1e6:.3f} MB, "
                  f"{v['seconds']:.3f} s, {v['mb_per_s']} MB/s")
        print(f"  shouldPass=true  flagged with syntax error: "
              f"{summary['shouldPass_true_rumoca_error']} / {summary['shouldPass_true']}")
        print(f"  shouldPass=false flagged with syntax error: "
              f"{summary['shouldPass_false_rumoca_error']} / {summary['shouldPass_false']}")
        print(f"    of which syntax-error cases:  {summary['syntax_error_cases_rumoca_error']}"
              f" / {summary['syntax_error_cases']}")
        print(f"    of which semantic cases:      {summary['nonsyntax_false_rumoca_error']}")
        for p, m in summary["true_with_rumoca_error"]:
            print(f"  true but rumoca error: {p}: {m}")
        for p in summary["syntax_cases_missed_by_rumoca"]:
            print(f"  syntax case rumoca accepts: {p}")
        for p, m in summary["nonsyntax_false_with_rumoca_error"]:
            print(f"  semantic case rumoca rejects at parse: {p}: {m}")
        if args.rumoca_json:
            Path(args.rumoca_json).write_text(json.dumps(summary, indent=2) + "\n")

    if args.json:
        out = {
            "suite": str(suite),
            "counts": {"tests": len(recs), "shouldPass_true": n_true,
                       "shouldPass_false": n_false, "syntax_error": n_syn},
            "tests": [
                {k: r[k] for k in ("path", "model", "shouldPass", "sections",
                                   "syntax_error", "reason", "info_text")}
                | ({"rumoca_syntax_error": r["rumoca_syntax_error"]}
                   if "rumoca_syntax_error" in r else {})
                for r in recs
            ],
        }
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 3 if unreviewed else 0


if __name__ == "__main__":
    sys.exit(main())
