"""The generated blocks of a docs page: `<!-- KIND table NAME: begin ... -->` ... `<!-- KIND table NAME: end -->`.

fill() replaces the body of every such block with renderers[NAME](source(NAME)), keeps the marker
lines as they are, and fails (naming the page) on a block no renderer knows or a renderer with no
block. Used by scripts/paper_tables.py and scripts/perf_tables.py.
"""

import re
import sys


def fill(doc, kind, renderers, source, doc_path):
    found = set()

    def replace(match):
        name = match.group(1)
        if name not in renderers:
            sys.exit("%s: unknown %s table %r" % (doc_path, kind, name))
        found.add(name)
        return match.group(0).split("\n", 1)[0] + "\n" + renderers[name](source(name)) + match.group(2)

    pattern = r"<!-- %s table ([\w-]+): begin[^\n]*\n.*?(<!-- %s table \1: end -->)" % (kind, kind)
    doc = re.sub(pattern, replace, doc, flags=re.S)
    missing = set(renderers) - found
    if missing:
        sys.exit("%s: no markers for the %s tables %s" % (doc_path, kind, ", ".join(sorted(missing))))
    return doc
