#!/usr/bin/env python3
"""The API registry: one machine-readable description of comocap's public C API, and what is
generated from it.

Source of truth: the public headers (sdk/include/comocap/*.h, plugin/include/comocap/comocap_plugin.h)
and the plugin table's layout (sdk/api/plugin_table.txt). The headers stay hand-written because they
are what a user reads and what Doxygen renders: each contract sits next to its declaration. This
script parses them with the header grammar the project writes in (one declaration per statement,
doc comments before declarations, `/**< */` after fields and enumerants), refuses a header that
breaks the API rules (below), writes the registry (sdk/api/registry.json) and generates the
mechanical files:

  plugin/include/comocap/comocap_plugin.h   the table struct and its size macros (between markers)
  plugin/src/plugin_table.inc               make_table's body and the table's offset checks
  tests/plugin/struct_layout.c              every struct's size and offsets, for the C# binding test
  sdk/src/api/names.inc                     result and structure-type names
  plugin/unity/ComocapNative.g.cs           the C# enums, structs and the native table
  docs/api-reference.md                     the reference lists (between markers)

Rules checked (a failure names the declaration):
  - every function, struct, enum, handle and macro is documented;
  - every struct begins with `comocap_structure_type type` and `next`, names its tag in the type
    field's comment, the tag is an enumerant of comocap_structure_type inside its header's range,
    and a <STRUCT>_INIT macro starts with that tag;
  - every handle type has a destroy and a last-error call (the plugin inbox through the table);
  - a returned or written-out string states its lifetime ("static", "valid until", "owned by");
  - arrays out use the two-call idiom (capacity, out_count, array): no fixed-size array parameter;
  - booleans are comocap_bool32 (a field or parameter documented "non-zero" must be one);
  - every function of a header in the table is in the table, once, and the table names no other.

  api_registry.py --write   regenerate every file
  api_registry.py --check   fail (with a diff) when a generated file is not what the headers give
"""

import difflib
import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEADERS = [
    "sdk/include/comocap/comocap.h",
    "sdk/include/comocap/comocap_schedule.h",
    "sdk/include/comocap/comocap_sim.h",
    "sdk/include/comocap/comocap_avatar.h",
    "sdk/include/comocap/comocap_io.h",
    "sdk/include/comocap/comocap_render.h",
    "plugin/include/comocap/comocap_plugin.h",
]
# The structure type tags of each header: one enum (comocap_structure_type in comocap.h), one range
# per header. The tracker's two headers share the first range.
TAG_RANGES = {
    "comocap.h": (1, 99), "comocap_schedule.h": (1, 99), "comocap_sim.h": (100, 199),
    "comocap_io.h": (200, 299), "comocap_avatar.h": (300, 399), "comocap_render.h": (400, 499),
    "comocap_plugin.h": (500, 599),
}
TABLE_FILE = "sdk/api/plugin_table.txt"


class ApiError(Exception):
    pass


def fail(msg):
    raise ApiError(msg)


# ---- parsing -----------------------------------------------------------------------------------

def clean_doc(text):
    """The text of a /** */ or /**< */ comment, one line."""
    text = re.sub(r"^/\*\*<?", "", text)
    text = re.sub(r"\*/$", "", text)
    lines = [re.sub(r"^\s*\*? ?", "", l) for l in text.split("\n")]
    return " ".join(l.strip() for l in lines if l.strip()).strip()


def tokens(src):
    """Splits a header into (kind, text, line): 'doc', 'tdoc' (trailing /**<), 'pp' (a
    preprocessor line, continuations joined), 'stmt' (C text up to ; or a brace group end)."""
    out = []
    i, n, line = 0, len(src), 1
    buf, buf_line = [], None
    depth = 0
    while i < n:
        c = src[i]
        if src.startswith("/*", i):
            j = src.index("*/", i) + 2
            text = src[i:j]
            if text.startswith("/**<"):
                out.append(("tdoc", clean_doc(text), line))
            elif text.startswith("/**") and not text.startswith("/***"):
                out.append(("doc", clean_doc(text), line))
            line += text.count("\n")
            i = j
            continue
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
            continue
        if c == "#" and (i == 0 or src[i - 1] == "\n" or src[:i].rstrip(" ").endswith("\n")):
            j = i
            while True:
                k = src.find("\n", j)
                if k < 0:
                    k = n
                if src[j:k].rstrip().endswith("\\"):
                    j = k + 1
                    continue
                break
            text = src[i:k]
            # a trailing doc comment on a #define belongs to it
            m = re.search(r"/\*\*<(.*?)\*/", text, re.S)
            tdoc = clean_doc("/**<" + m.group(1) + "*/") if m else None
            text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
            out.append(("pp", re.sub(r"\\\n", " ", text).strip(), line, tdoc))
            line += src[i:k].count("\n")
            i = k
            continue
        if c == "\n":
            line += 1
        if not buf and c.isspace():
            i += 1
            continue
        if not buf:
            buf_line = line
        buf.append(c)
        if c == "{":
            depth += 1
            out.append(("open", "".join(buf), buf_line))
            buf = []
        elif c == "}":
            depth -= 1
            text = "".join(buf)
            out.append(("close", text, buf_line))
            buf = []
        elif c == ";":
            out.append(("stmt", "".join(buf), buf_line))
            buf = []
        i += 1
    return out


def norm(s):
    return re.sub(r"\s+", " ", s).strip()


def parse_param(text):
    text = norm(text)
    if text == "void":
        return None
    m = re.match(r"^(.*?)([A-Za-z_]\w*)\s*(\[[^\]]*\])?$", text)
    if not m:
        fail("cannot parse parameter %r" % text)
    ctype = norm(m.group(1))
    array = m.group(3)[1:-1].strip() if m.group(3) else None
    return {"type": ctype, "name": m.group(2), "array": array}


def split_params(s):
    parts, depth, cur = [], 0, ""
    for ch in s:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return parts


def parse_header(path, reg):
    header = os.path.basename(path)
    src = open(os.path.join(ROOT, path), encoding="utf-8").read()
    toks = tokens(src)
    pending_doc = None
    i = 0
    while i < len(toks):
        t = toks[i]
        kind = t[0]
        if kind == "doc":
            pending_doc = t[1]
            i += 1
            continue
        if kind == "tdoc":
            i += 1
            continue
        if kind == "pp":
            text, line, tdoc = t[1], t[2], t[3]
            m = re.match(r"#define\s+(COMOCAP_\w+)(\([^)]*\))?\s*(.*)$", text)
            if m and not m.group(1).endswith("_H_"):
                name, args, value = m.group(1), m.group(2), m.group(3).strip()
                doc = tdoc or pending_doc
                if name.endswith("_INIT") and not args:
                    reg["inits"][name] = {"header": header, "value": norm(value), "line": line}
                elif value and name not in ("COMOCAP_API", "COMOCAP_PLUGIN_EXPORT"):
                    if not doc:
                        fail("%s:%d: macro %s is not documented" % (path, line, name))
                    reg["macros"].append({"name": name, "header": header, "args": args,
                                          "value": norm(value), "doc": doc})
            pending_doc = None
            i += 1
            continue
        if kind == "open":
            text, line = norm(t[1]), t[2]
            if text.startswith('extern "C"'):
                i += 1
                continue
            m = re.match(r"typedef (enum|struct) (\w+) \{$", text)
            if not m:
                fail("%s:%d: unexpected block %r" % (path, line, text))
            what, name = m.group(1), m.group(2)
            doc = pending_doc
            pending_doc = None
            # collect the body up to the matching close
            body = []
            depth = 1
            j = i + 1
            while depth:
                tj = toks[j]
                if tj[0] == "open":
                    depth += 1
                elif tj[0] == "close":
                    depth -= 1
                body.append(tj)
                j += 1
            tail = toks[j]  # "} name;" comes as close + stmt: the close holds "}", the stmt " name;"
            closing = norm(body[-1][1])
            alias = norm(tail[1]).rstrip(";").strip() if tail[0] == "stmt" else ""
            if alias != name:
                fail("%s:%d: typedef %s %s must be named %s" % (path, line, what, name, name))
            if what == "enum":
                parse_enum(path, header, name, doc, body, closing, line, reg)
            else:
                parse_struct(path, header, name, doc, body, line, reg)
            i = j + 1
            continue
        if kind == "close":
            i += 1
            continue
        if kind == "stmt":
            text, line = norm(t[1]), t[2]
            m = re.match(r"typedef struct (\w+)_T\* (\w+);$", text)
            if m:
                if not pending_doc:
                    fail("%s:%d: handle %s is not documented" % (path, line, m.group(2)))
                reg["handles"].append({"name": m.group(2), "header": header, "doc": pending_doc})
            elif text.startswith("COMOCAP_API ") or text.startswith("COMOCAP_PLUGIN_EXPORT "):
                parse_function(path, header, text, pending_doc, line, reg)
            elif text.startswith("typedef ") and "(*" in text:
                pass  # the entry point's pointer type
            elif re.match(r"typedef (u?int\d+_t) (comocap_\w+);$", text):
                m = re.match(r"typedef (u?int\d+_t) (comocap_\w+);$", text)
                if not pending_doc:
                    fail("%s:%d: typedef %s is not documented" % (path, line, m.group(2)))
                reg["typedefs"].append({"name": m.group(2), "type": m.group(1), "header": header,
                                        "doc": pending_doc})
            else:
                fail("%s:%d: unexpected declaration %r" % (path, line, text))
            pending_doc = None
            i += 1
            continue
        i += 1


def parse_enum(path, header, name, doc, body, closing, line, reg):
    if not doc:
        fail("%s:%d: enum %s is not documented" % (path, line, name))
    # enumerants: the text between the braces, with their docs (leading /** or trailing /**<)
    items = []
    text_parts = []
    for tk in body:
        if tk[0] in ("doc", "tdoc"):
            text_parts.append((tk[0], tk[1]))
        elif tk[0] in ("stmt", "close"):
            text_parts.append(("text", tk[1]))
    # rebuild: split text on commas, attach docs
    value = -1
    lead_doc = None
    for kind, txt in text_parts:
        if kind == "doc":
            lead_doc = txt
            continue
        if kind == "tdoc":
            if items:
                items[-1]["doc"] = txt
            continue
        for piece in txt.replace("}", "").split(","):
            piece = norm(piece)
            if not piece:
                continue
            m = re.match(r"^(COMOCAP_\w+)(?: = (.+))?$", piece)
            if not m:
                fail("%s: enum %s: cannot parse %r" % (path, name, piece))
            if m.group(2) is not None:
                v = m.group(2)
                value = int(v, 0) if re.match(r"^-?(0x[0-9A-Fa-f]+|\d+)$", v) else v
            else:
                value = value + 1
            items.append({"name": m.group(1), "value": value, "doc": lead_doc})
            lead_doc = None
    reg["enums"].append({"name": name, "header": header, "doc": doc, "values": items})


def parse_struct(path, header, name, doc, body, line, reg):
    if not doc:
        fail("%s:%d: struct %s is not documented" % (path, line, name))
    fields = []
    lead = None
    for tk in body:
        if tk[0] == "doc":
            lead = tk[1]
        elif tk[0] == "tdoc":
            if fields:
                fields[-1]["doc"] = tk[1] if not fields[-1]["doc"] else fields[-1]["doc"] + " " + tk[1]
        elif tk[0] == "stmt":
            text = norm(tk[1]).rstrip(";")
            fn = re.match(r"^(.+?)\(\*(\w+)\)\((.*)\)$", text)
            if fn:
                params = [p for p in (parse_param(x) for x in split_params(fn.group(3))) if p]
                fields.append({"name": fn.group(2), "type": "fnptr", "returns": norm(fn.group(1)),
                               "params": params, "array": None, "doc": lead})
            else:
                p = parse_param(text)
                p["doc"] = lead
                fields.append(p)
            lead = None
    reg["structs"].append({"name": name, "header": header, "doc": doc, "fields": fields})


def parse_function(path, header, text, doc, line, reg):
    m = re.match(r"^(?:COMOCAP_API|COMOCAP_PLUGIN_EXPORT) (.+?)\b(comocap_\w+)\((.*)\);$", text)
    if not m:
        fail("%s:%d: cannot parse function %r" % (path, line, text))
    if not doc:
        fail("%s:%d: function %s is not documented" % (path, line, m.group(2)))
    params = [p for p in (parse_param(x) for x in split_params(m.group(3))) if p]
    reg["functions"].append({"name": m.group(2), "header": header, "returns": norm(m.group(1)),
                             "params": params, "doc": doc})


def read_table():
    """sdk/api/plugin_table.txt: the table's members in slot order."""
    version, groups = None, []
    for n, raw in enumerate(open(os.path.join(ROOT, TABLE_FILE), encoding="utf-8"), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("version "):
            version = line.split()[1]
            continue
        m = re.match(r"^minor (\d+) (\S+): (.+)$", line)
        if m:
            groups.append({"minor": int(m.group(1)), "header": m.group(2), "title": m.group(3),
                           "members": []})
            continue
        m = re.match(r"^(\w+)(?: = (\S+))?(?: : (.+))?$", line)
        if not m or not groups:
            fail("%s:%d: cannot parse %r" % (TABLE_FILE, n, line))
        groups[-1]["members"].append({"member": m.group(1), "impl": m.group(2),
                                      "signature": m.group(3)})
    if not version:
        fail("%s: no version line" % TABLE_FILE)
    return version, groups


# ---- the registry ------------------------------------------------------------------------------

STRING_LIFETIME = re.compile(r"static|valid until|owned by|lifetime", re.I)


def thread_rule(fn, handle_names):
    doc = fn["doc"]
    m = re.search(r"(Threads?:[^.]*\.)", doc)
    if m:
        return m.group(1)
    if re.search(r"\bany thread\b", doc, re.I):
        return "any thread"
    handles = [p["name"] for p in fn["params"] if p["type"] in handle_names]
    if handles:
        return "calls on %s must not overlap (comocap.h, Threads)" % handles[0]
    return "any thread (takes no handle)"


def build(reg, table_version, groups):
    handle_names = {h["name"] for h in reg["handles"]}
    result_enum = next(e for e in reg["enums"] if e["name"] == "comocap_result")
    error_names = {v["name"][len("COMOCAP_ERROR_"):]: v["name"] for v in result_enum["values"]
                   if v["name"].startswith("COMOCAP_ERROR_")}
    tag_enum = next(e for e in reg["enums"] if e["name"] == "comocap_structure_type")
    tags = {v["name"]: v["value"] for v in tag_enum["values"]}
    fn_names = {f["name"] for f in reg["functions"]}

    # structs
    for s in reg["structs"]:
        if s["name"] == "comocap_plugin_api":
            continue
        f = s["fields"]
        if "plain data: no type tag" in s["doc"]:
            # an element of an array inside another struct; never passed to a call on its own
            for fn in reg["functions"]:
                if any(p["type"].rstrip("*").replace("const ", "") == s["name"] for p in fn["params"]):
                    fail("struct %s is passed to %s: it needs a type tag" % (s["name"], fn["name"]))
            s["tag"] = None
            for fld in f:
                if not fld.get("doc"):
                    fail("%s.%s is not documented" % (s["name"], fld["name"]))
            continue
        if len(f) < 2 or f[0]["type"] != "comocap_structure_type" or f[0]["name"] != "type" \
                or f[1]["name"] != "next":
            fail("struct %s must begin with comocap_structure_type type and next" % s["name"])
        m = re.search(r"(COMOCAP_TYPE_\w+)", f[0]["doc"] or "")
        if not m or m.group(1) not in tags:
            fail("struct %s: its type field names no known tag" % s["name"])
        s["tag"] = m.group(1)
        lo, hi = TAG_RANGES[s["header"]]
        if not lo <= tags[s["tag"]] <= hi:
            fail("struct %s: tag %s = %d is outside %s's range %d-%d" %
                 (s["name"], s["tag"], tags[s["tag"]], s["header"], lo, hi))
        init = s["name"].upper() + "_INIT"
        if init not in reg["inits"]:
            fail("struct %s has no %s macro" % (s["name"], init))
        if not reg["inits"][init]["value"].startswith("{" + s["tag"] + ","):
            fail("%s does not start with %s" % (init, s["tag"]))
        s["init"] = init
        for fld in f:
            if re.search(r"\bnon-zero\b", fld.get("doc") or "") and \
                    fld["type"].replace("const ", "").rstrip("*") != "comocap_bool32":
                fail("%s.%s is a boolean: make it comocap_bool32" % (s["name"], fld["name"]))
            if not fld.get("doc"):
                fail("%s.%s is not documented" % (s["name"], fld["name"]))
    tag_users = {}
    for s in reg["structs"]:
        if s.get("tag"):
            if s["tag"] in tag_users:
                fail("tag %s is used by %s and %s" % (s["tag"], tag_users[s["tag"]], s["name"]))
            tag_users[s["tag"]] = s["name"]
    for t in tags:
        if t not in tag_users and t not in ("COMOCAP_TYPE_UNKNOWN", "COMOCAP_TYPE_MAX_ENUM"):
            fail("tag %s is used by no struct" % t)

    # functions
    for fn in reg["functions"]:
        fn["thread"] = thread_rule(fn, handle_names)
        fn["errors"] = sorted({error_names[w] for w in re.findall(r"\b([A-Z][A-Z_]+[A-Z])\b", fn["doc"])
                               if w in error_names}, key=lambda n: -next(
                                   v["value"] for v in result_enum["values"] if v["name"] == n))
        if fn["returns"] == "const char*" and not STRING_LIFETIME.search(fn["doc"]):
            fail("%s returns a string without saying how long it lives" % fn["name"])
        for p in fn["params"]:
            if p["array"] and p["name"].startswith("out_"):
                fail("%s: %s is a fixed-size array out: use the two-call idiom" % (fn["name"], p["name"]))
            if p["type"] == "const char**" and not STRING_LIFETIME.search(fn["doc"]):
                fail("%s writes out a string without saying how long it lives" % fn["name"])
        names = [p["name"] for p in fn["params"]]
        fn["two_call"] = "capacity" in names and ("out_count" in names or "out_size" in names)
        if "capacity" in names and not fn["two_call"]:
            fail("%s takes a capacity without out_count" % fn["name"])
        out_handles = [p for p in fn["params"] if p["type"].endswith("*") and
                       p["type"][:-1] in handle_names and p["name"].startswith("out_")]
        if out_handles:
            h = out_handles[0]["type"][:-1]
            fn["creates"] = h
            fn["ownership"] = "the caller owns *%s and destroys it with %s_destroy" % (
                out_handles[0]["name"], h)
        elif fn["returns"] == "const char*" or any(p["type"] == "const char**" for p in fn["params"]):
            fn["ownership"] = "the string belongs to the SDK (lifetime in the description)"
        else:
            fn["ownership"] = "the caller owns every buffer it passes; the SDK copies what it keeps"
    for h in reg["handles"]:
        if h["header"] == "comocap_plugin.h":
            continue
        for suffix in ("_destroy", "_last_error"):
            if h["name"] + suffix not in fn_names:
                fail("handle %s has no %s%s" % (h["name"], h["name"], suffix))

    # the plugin table
    table_headers = {g["header"] for g in groups}
    listed = {}
    members = []
    for g in groups:
        for m in g["members"]:
            impl = m["impl"] or "comocap_" + m["member"]
            if m["member"] in listed:
                fail("%s: %s is listed twice" % (TABLE_FILE, m["member"]))
            listed[m["member"]] = impl
            if m["signature"]:
                sig = re.match(r"^(.+?) \((.*)\)$", m["signature"])
                if not sig:
                    fail("%s: cannot parse the signature of %s" % (TABLE_FILE, m["member"]))
                returns = sig.group(1)
                params = [p for p in (parse_param(x) for x in split_params(sig.group(2))) if p]
                doc = None
            else:
                fn = next((f for f in reg["functions"] if f["name"] == impl), None)
                if fn is None:
                    fail("%s: %s names %s, which no header declares" % (TABLE_FILE, m["member"], impl))
                if fn["header"] != g["header"]:
                    fail("%s: %s is declared in %s, not in its group's %s" %
                         (TABLE_FILE, impl, fn["header"], g["header"]))
                returns, params, doc = fn["returns"], fn["params"], fn["doc"]
            members.append({"member": m["member"], "impl": impl, "minor": g["minor"],
                            "group": g["title"], "header": g["header"], "returns": returns,
                            "params": params})
    for fn in reg["functions"]:
        if fn["header"] in table_headers and fn["name"] != "comocap_plugin_get_api" and \
                fn["name"] not in listed.values():
            fail("%s (%s) is missing from %s" % (fn["name"], fn["header"], TABLE_FILE))
    minors = [g["minor"] for g in groups]
    if minors != sorted(minors) or minors[0] != 0 or sorted(set(minors)) != list(range(max(minors) + 1)):
        fail("%s: the groups' minors must run 0, 1, ... in order" % TABLE_FILE)
    reg["plugin_table"] = {"version": table_version, "groups": [
        {"minor": g["minor"], "header": g["header"], "title": g["title"]} for g in groups],
        "members": members}
    reg.pop("inits_line", None)
    return reg


def load():
    reg = {"handles": [], "enums": [], "structs": [], "functions": [], "macros": [], "inits": {},
           "typedefs": []}
    for h in HEADERS:
        parse_header(h, reg)
    version, groups = read_table()
    return build(reg, version, groups)


# ---- generators --------------------------------------------------------------------------------

GENERATED = "generated by scripts/api_registry.py from the public headers and sdk/api/plugin_table.txt: do not edit"


def c_decl(ctype, name, array=None):
    return "%s %s%s" % (ctype, name, "[%s]" % array if array else "")


def gen_table_block(reg):
    t = reg["plugin_table"]
    major = t["version"].split(".")[0]
    out = []
    cur = None
    for m in t["members"]:
        if m["group"] != cur:
            if cur is not None:
                out.append("  /** @} */")
                out.append("")
            cur = m["group"]
            out.append("  /** @name %s.%d, %s: %s */" % (major, m["minor"], m["header"], m["group"]))
            out.append("  /** @{ */")
        params = ", ".join(c_decl(p["type"], p["name"], p["array"]) for p in m["params"]) or "void"
        if m["impl"].startswith("comocap_"):
            doc = "%s of %s: same arguments, results and contract" % (m["impl"], m["header"])
        else:
            doc = "see \"The inbox functions\" above"
        out.append("  %s (*%s)(%s); /**< %s */" % (m["returns"], m["member"], params, doc))
    out.append("  /** @} */")
    return "\n".join(out)


def minors(t):
    return sorted({g["minor"] for g in t["groups"]})


def gen_table_sizes(reg):
    t = reg["plugin_table"]
    major = t["version"].split(".")[0]
    out = []
    for minor in minors(t):
        last = [m for m in t["members"] if m["minor"] == minor][-1]["member"]
        out.append("/** The size of the %s.%d table: every member up to %s. */" % (major, minor, last))
        out.append("#define COMOCAP_PLUGIN_API_SIZE_%s_%d \\\n  (offsetof(comocap_plugin_api, %s) + sizeof(void (*)(void)))"
                   % (major, minor, last))
    return "\n".join(out)


def gen_table_versions(reg):
    t = reg["plugin_table"]
    major = t["version"].split(".")[0]
    out = []
    for minor in minors(t):
        heads = []
        for g in t["groups"]:
            if g["minor"] == minor and g["header"] not in heads:
                heads.append(g["header"])
        out.append("/** %s.%d: every function of %s, and the inbox. */" % (major, minor, ", ".join(heads)))
        out.append("#define COMOCAP_PLUGIN_API_VERSION_%s_%d COMOCAP_MAKE_VERSION(%s, %d, 0)"
                   % (major, minor, major, minor))
    out.append("/** The newest table version this header describes: pass it to comocap_plugin_get_api. */")
    out.append("#define COMOCAP_PLUGIN_API_VERSION COMOCAP_PLUGIN_API_VERSION_%s_%d" %
               (major, minors(t)[-1]))
    return "\n".join(out)


def replace_block(text, name, body, path):
    begin = "/* ---- generated: %s (%s) ---- */" % (name, GENERATED)
    end = "/* ---- end of generated: %s ---- */" % name
    pattern = re.compile(r"/\* ---- generated: %s \(.*?\) ---- \*/\n.*?/\* ---- end of generated: %s ---- \*/"
                         % (re.escape(name), re.escape(name)), re.S)
    if not pattern.search(text):
        fail("%s: no generated block %r" % (path, name))
    return pattern.sub(lambda _m: begin + "\n" + body + "\n" + end, text)


def gen_plugin_header(reg, current):
    text = replace_block(current, "versions", gen_table_versions(reg), "comocap_plugin.h")
    text = replace_block(text, "table members", gen_table_block(reg), "comocap_plugin.h")
    return replace_block(text, "table sizes", gen_table_sizes(reg), "comocap_plugin.h")


def gen_plugin_inc(reg):
    t = reg["plugin_table"]
    out = ["// " + GENERATED + ".", "// Included by plugin/src/plugin_api.cpp.", ""]
    out.append("// The bytes each minor covers: the end of its last member.")
    out.append("constexpr uint32_t kSizeOfMinor[] = {")
    major = t["version"].split(".")[0]
    for minor in minors(t):
        out.append("    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_%s_%d)," % (major, minor))
    out.append("};")
    out.append("")
    out.append("// The layout is frozen within a major: each member's slot, as the registry gives it.")
    out.append('static_assert(offsetof(comocap_plugin_api, struct_size) == 0, "size first");')
    out.append('static_assert(offsetof(comocap_plugin_api, version) == 4, "version second");')
    for k, m in enumerate(t["members"]):
        out.append('static_assert(offsetof(comocap_plugin_api, %s) == 8 + %d * sizeof(void*), "slot %d");'
                   % (m["member"], k, k))
    out.append('static_assert(sizeof(comocap_plugin_api) == 8 + %d * sizeof(void*), "%d members");'
               % (len(t["members"]), len(t["members"])))
    out.append("")
    out.append("constexpr comocap_plugin_api make_table(uint32_t minor) {")
    out.append("  comocap_plugin_api t{};")
    out.append("  t.struct_size = kSizeOfMinor[minor];")
    out.append("  t.version = COMOCAP_MAKE_VERSION(kMajor, minor, kPatch);")
    cur = 0
    for m in t["members"]:
        if m["minor"] != cur:
            out.append("  if (minor < %d) return t;  // an older table stays NULL past its size" % m["minor"])
            cur = m["minor"]
        out.append("  t.%s = %s;" % (m["member"], m["impl"]))
    out.append("  return t;")
    out.append("}")
    out.append("")
    out.append("const comocap_plugin_api kTables[] = {%s};" % ", ".join(
        "make_table(%d)" % minor for minor in minors(t)))
    return "\n".join(out) + "\n"


def pascal(name):
    return "".join(p[:1].upper() + p[1:] for p in name.split("_") if p)


CS_PREFIX = {"comocap_plugin_inbox_": "Inbox", "comocap_": ""}


def cs_struct_name(cname):
    for pre, rep in (("comocap_plugin_inbox_", "Inbox"), ("comocap_", "")):
        if cname.startswith(pre):
            return rep + pascal(cname[len(pre):])
    return pascal(cname)


def gen_struct_layout(reg):
    out = ["/* Prints the size of every struct of the public headers, and the offset of each field, under",
           " * the names the C# binding uses (\"RangeMeasurement 56\", \"RangeMeasurement.Range 32\"). The C#",
           " * binding's test compares them with Marshal.SizeOf / Marshal.OffsetOf, so a binding struct that",
           " * drifts from the header fails a test instead of corrupting memory.",
           " *   struct_layout [OUTPUT_FILE]   (default: standard output)",
           " * " + GENERATED + ". */",
           "#include <comocap/comocap_plugin.h>",
           "#include <stdio.h>",
           "",
           "#define SIZE(cs, c) printf(\"%s %u\\n\", cs, (unsigned)sizeof(c))",
           "#define FIELD(cs, c, csfield, cfield) printf(\"%s.%s %u\\n\", cs, csfield, (unsigned)offsetof(c, cfield))",
           "",
           "int main(int argc, char** argv) {",
           "  if (argc == 2 && freopen(argv[1], \"w\", stdout) == NULL) {",
           "    perror(argv[1]);",
           "    return 1;",
           "  }"]
    for s in reg["structs"]:
        if s["name"] == "comocap_plugin_api" or s["header"] == "comocap_render.h":
            continue
        cs = cs_struct_name(s["name"])
        out.append('  SIZE("%s", %s);' % (cs, s["name"]))
        for f in s["fields"]:
            out.append('  FIELD("%s", %s, "%s", %s);' % (cs, s["name"], pascal(f["name"]), f["name"]))
    out.append("  return 0;")
    out.append("}")
    return "\n".join(out) + "\n"


def gen_names(reg):
    out = ["// " + GENERATED + ".", "// Included by sdk/src/api/api_tracker.cpp.", "",
           "const char* result_name(comocap_result r) {", "  switch (r) {"]
    res = next(e for e in reg["enums"] if e["name"] == "comocap_result")
    for v in res["values"]:
        if v["name"].endswith("_MAX_ENUM"):
            continue
        out.append("    case %s: return \"%s\";" % (v["name"], v["name"]))
    out.append("    default: return \"COMOCAP_RESULT_UNKNOWN\";")
    out.append("  }")
    out.append("}")
    out.append("")
    out.append("const char* structure_type_name(comocap_structure_type t) {")
    out.append("  switch (t) {")
    tag = next(e for e in reg["enums"] if e["name"] == "comocap_structure_type")
    for v in tag["values"]:
        if v["name"].endswith("_MAX_ENUM"):
            continue
        out.append("    case %s: return \"%s\";" % (v["name"], v["name"]))
    out.append("    default: return \"COMOCAP_TYPE_UNKNOWN\";")
    out.append("  }")
    out.append("}")
    return "\n".join(out) + "\n"


# C types to C# (blittable, no unsafe code): fixed arrays of 3 and 9 doubles map to the binding's
# Double3 / Double3x3; other arrays to a run of fields named Name0, Name1, ...
CS_SCALARS = {"uint32_t": "uint", "int32_t": "int", "uint64_t": "ulong", "int64_t": "long",
              "double": "double", "float": "float", "uint16_t": "ushort", "uint8_t": "byte",
              "size_t": "UIntPtr", "comocap_bool32": "int", "comocap_range_flags": "uint",
              "comocap_status_flags": "uint", "comocap_result": "Result",
              "comocap_structure_type": "StructureType"}


def cs_enum_name(cname):
    return pascal(cname[len("comocap_"):])


def cs_type(reg, ctype):
    enums = {e["name"] for e in reg["enums"]}
    structs = {s["name"] for s in reg["structs"]}
    if ctype in CS_SCALARS:
        return CS_SCALARS[ctype]
    if ctype in enums:
        return cs_enum_name(ctype)
    if ctype in structs:
        return cs_struct_name(ctype)
    if ctype.endswith("*"):
        return "IntPtr"
    fail("no C# type for %s" % ctype)


def cs_enumerant(ename, vname):
    stems = {"comocap_result": "COMOCAP_", "comocap_structure_type": "COMOCAP_TYPE_",
             "comocap_human_bone": "COMOCAP_BONE_", "comocap_method": "COMOCAP_METHOD_",
             "comocap_structure": "COMOCAP_STRUCTURE_", "comocap_sim_timing": "COMOCAP_SIM_TIMING_",
             "comocap_apply_mode": "COMOCAP_APPLY_", "comocap_render_target": "COMOCAP_RENDER_",
             "comocap_schedule_gain_model": "COMOCAP_SCHEDULE_GAIN_"}
    stem = stems.get(ename, "COMOCAP_")
    n = vname[len(stem):] if vname.startswith(stem) else vname[len("COMOCAP_"):]
    return pascal(n.lower())


def gen_csharp(reg):
    out = ["// ComocapNative.g.cs - " + GENERATED + ".",
           "// The C enums and structs of the public headers, field for field, and the plugin's native table;",
           "// Comocap.cs adds the wrappers (defaults, handles, delegates).",
           "using System;", "using System.Runtime.InteropServices;", "", "namespace Comocap", "{"]
    for e in reg["enums"]:
        if e["header"] == "comocap_render.h":
            continue
        out.append("    /// <summary>%s (%s).</summary>" % (e["name"], e["header"]))
        out.append("    public enum %s : int" % cs_enum_name(e["name"]))
        out.append("    {")
        for v in e["values"]:
            if v["name"].endswith("_MAX_ENUM") or not isinstance(v["value"], int):
                continue
            out.append("        %s = %d," % (cs_enumerant(e["name"], v["name"]), v["value"]))
        out.append("    }")
        out.append("")
    for s in reg["structs"]:
        if s["name"] == "comocap_plugin_api" or s["header"] == "comocap_render.h":
            continue
        out.append("    /// <summary>%s (%s).</summary>" % (s["name"], s["header"]))
        out.append("    [StructLayout(LayoutKind.Sequential)]")
        out.append("    public partial struct %s" % cs_struct_name(s["name"]))
        out.append("    {")
        for f in s["fields"]:
            name = pascal(f["name"])
            if f["array"]:
                if f["type"] == "double" and f["array"] == "3":
                    out.append("        public Double3 %s;" % name)
                elif f["type"] == "double" and f["array"] == "9":
                    out.append("        public Double3x3 %s;" % name)
                else:
                    n = int(f["array"])
                    out.append("        [MarshalAs(UnmanagedType.ByValArray, SizeConst = %d)] public %s[] %s;"
                               % (n, cs_type(reg, f["type"]), name))
            else:
                out.append("        public %s %s;" % (cs_type(reg, f["type"]), name))
        out.append("    }")
        out.append("")
    t = reg["plugin_table"]
    out.append("    /// <summary>comocap_plugin_api: the table, one function pointer per member, in slot order.</summary>")
    out.append("    [StructLayout(LayoutKind.Sequential)]")
    out.append("    internal struct NativeTable")
    out.append("    {")
    out.append("        public uint StructSize, Version;")
    for m in t["members"]:
        out.append("        public IntPtr %s;" % pascal(m["member"]))
    out.append("    }")
    out.append("")
    out.append("    internal static class TableVersion")
    out.append("    {")
    major = int(t["version"].split(".")[0])
    out.append("        public const uint Major = %d, Minor = %d;" % (major, minors(t)[-1]))
    out.append("    }")
    out.append("}")
    return "\n".join(out) + "\n"


def md_escape(s):
    return (s or "").replace("|", "\\|")


def gen_reference(reg):
    out = []
    by_header = {}
    for fn in reg["functions"]:
        by_header.setdefault(fn["header"], []).append(fn)
    t = reg["plugin_table"]
    in_table = {m["impl"]: "%s.%d" % (t["version"].split(".")[0], m["minor"]) for m in t["members"]}
    out.append("| header | functions | structs | enums | handles | in the plugin table |")
    out.append("| --- | --- | --- | --- | --- | --- |")
    for h in [os.path.basename(x) for x in HEADERS]:
        fns = by_header.get(h, [])
        out.append("| `%s` | %d | %d | %d | %d | %s |" % (
            h, len(fns), sum(1 for s in reg["structs"] if s["header"] == h and s["name"] != "comocap_plugin_api"),
            sum(1 for e in reg["enums"] if e["header"] == h), sum(1 for x in reg["handles"] if x["header"] == h),
            "yes" if any(g["header"] == h for g in t["groups"]) else "no"))
    out.append("")
    out.append("The plugin table (%s.%d) has %d members in %d groups." % (
        t["version"].split(".")[0], minors(t)[-1], len(t["members"]), len(t["groups"])))
    for h in [os.path.basename(x) for x in HEADERS]:
        fns = by_header.get(h, [])
        if not fns:
            continue
        out.append("")
        out.append("### `%s`" % h)
        out.append("")
        out.append("| function | threads | errors | table |")
        out.append("| --- | --- | --- | --- |")
        for fn in fns:
            errs = ", ".join(e[len("COMOCAP_ERROR_"):] for e in fn["errors"]) or "—"
            out.append("| `%s` | %s | %s | %s |" % (fn["name"], md_escape(fn["thread"]), errs,
                                                    in_table.get(fn["name"], "—")))
    out.append("")
    out.append("### Structure type tags")
    out.append("")
    out.append("| tag | value | struct | header |")
    out.append("| --- | --- | --- | --- |")
    tags = next(e for e in reg["enums"] if e["name"] == "comocap_structure_type")
    users = {s.get("tag"): s for s in reg["structs"]}
    for v in tags["values"]:
        if v["name"] in users:
            s = users[v["name"]]
            out.append("| `%s` | %d | `%s` | `%s` |" % (v["name"], v["value"], s["name"], s["header"]))
    return "\n".join(out)


def fill_markdown(text, body, path):
    pattern = re.compile(r"(<!-- api registry: begin[^\n]*-->\n).*?(<!-- api registry: end -->)", re.S)
    if not pattern.search(text):
        fail("%s: no api registry markers" % path)
    return pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)


def outputs(reg):
    files = {}
    p = "plugin/include/comocap/comocap_plugin.h"
    files[p] = gen_plugin_header(reg, open(os.path.join(ROOT, p), encoding="utf-8").read())
    files["plugin/src/plugin_table.inc"] = gen_plugin_inc(reg)
    files["tests/plugin/struct_layout.c"] = gen_struct_layout(reg)
    files["sdk/src/api/names.inc"] = gen_names(reg)
    files["plugin/unity/ComocapNative.g.cs"] = gen_csharp(reg)
    d = "docs/api-reference.md"
    files[d] = fill_markdown(open(os.path.join(ROOT, d), encoding="utf-8").read(), gen_reference(reg), d)
    slim = {k: v for k, v in reg.items() if k != "inits"}
    slim["inits"] = {k: v["value"] for k, v in sorted(reg["inits"].items())}
    files["sdk/api/registry.json"] = json.dumps(slim, indent=1, sort_keys=True) + "\n"
    return files


def main(argv):
    mode = argv[1] if len(argv) > 1 else "--check"
    try:
        if mode == "--write":
            # comocap_plugin.h is both read and written: regenerate until nothing changes.
            for _ in range(3):
                reg = load()
                files = outputs(reg)
                if all(os.path.exists(os.path.join(ROOT, p)) and
                       open(os.path.join(ROOT, p), encoding="utf-8").read() == t for p, t in files.items()):
                    break
                for path, text in files.items():
                    with open(os.path.join(ROOT, path), "w", encoding="utf-8") as f:
                        f.write(text)
                    print("api_registry: wrote %s" % path)
        reg = load()
        files = outputs(reg)
    except ApiError as e:
        sys.exit("api_registry: %s" % e)
    stale = []
    for path, text in files.items():
        full = os.path.join(ROOT, path)
        old = open(full, encoding="utf-8").read() if os.path.exists(full) else ""
        if old != text:
            if mode == "--write":
                with open(full, "w", encoding="utf-8") as f:
                    f.write(text)
                print("api_registry: wrote %s" % path)
            else:
                stale.append(path)
                sys.stdout.writelines(list(difflib.unified_diff(
                    old.splitlines(True), text.splitlines(True), path, path + " (generated)"))[:60])
    if stale:
        sys.exit("api_registry: %d generated file(s) differ from the headers: %s\n"
                 "run scripts/api_registry.py --write and review the difference"
                 % (len(stale), ", ".join(stale)))
    if mode == "--check":
        print("api_registry: %d functions, %d structs, %d enums, %d handles; %d table members; "
              "every generated file is up to date" % (len(reg["functions"]), len(reg["structs"]),
                                                      len(reg["enums"]), len(reg["handles"]),
                                                      len(reg["plugin_table"]["members"])))


if __name__ == "__main__":
    main(sys.argv)
