"""The C++ sources against .clang-format, as one JUnit case (test_summary counts it):
`check_format.py REPO OUT.xml`. A file that differs fails the case, named with its first change."""
import os
import subprocess
import sys
from xml.sax.saxutils import escape, quoteattr

repo, out = sys.argv[1], sys.argv[2]
files = sorted(os.path.relpath(os.path.join(d, f), repo)
               for top in ("src", "include", "test", "bench") for d, _, names in os.walk(os.path.join(repo, top))
               for f in names if f.endswith((".cpp", ".hpp", ".h")))
differ = []
for f in files:
    r = subprocess.run(["clang-format", "--dry-run", "-Werror", f], cwd=repo, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        differ.append(f + ": " + (r.stderr.strip().splitlines() or ["differs"])[0])
failure = ""
if differ:
    text = "%d of %d files differ from .clang-format (clang-format -i FILE):\n%s" % (len(differ), len(files),
                                                                                    "\n".join(differ))
    failure = "<failure message=%s>%s</failure>" % (quoteattr(text.splitlines()[0]), escape(text))
with open(out, "w") as f:
    f.write('<testsuite name="format" tests="1"><testcase classname="format" name="ClangFormat">%s</testcase>'
            '</testsuite>\n' % failure)
print("format: %d of %d files differ from .clang-format" % (len(differ), len(files)))
