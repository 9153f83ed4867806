"""Count gtest/rostest results in catkin's JUnit XML files; print 'N passed, N failed'."""
import glob
import sys
import xml.etree.ElementTree as ET

passed = failed = skipped = 0
for path in glob.glob(sys.argv[1] + "/**/*.xml", recursive=True):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        print(f"unreadable result file: {path}")
        failed += 1
        continue
    # rostest-*.xml holds one wrapper case per <test> of a .test file (did it run and report?);
    # the cases themselves are in rosunit-*.xml. Count a wrapper only when it failed.
    wrapper = path.rsplit("/", 1)[-1].startswith("rostest-")
    for case in root.iter("testcase"):
        bad = case.find("failure") if case.find("failure") is not None else case.find("error")
        if bad is not None:
            failed += 1
            print(f"FAILED: {case.get('classname')}.{case.get('name')}  ({path})")
            # What it said: CI logs keep only this summary.
            # The message's head (the assertion) and the text's tail (where it failed).
            # (rosunit writes both into the text, the assertion first.)
            text = [l for l in (bad.text or "").splitlines() if l.strip()]
            head = [l for l in (bad.get("message") or "").splitlines() if l.strip()][:3] or text[:3]
            for line in head + text[max(3, len(text) - 9):]:
                print("    " + line[:300])
        elif case.find("skipped") is not None or case.get("status") == "notrun":
            skipped += 1
        elif not wrapper:
            passed += 1
print(f"{passed} passed, {failed} failed" + (f", {skipped} skipped" if skipped else ""))
sys.exit(0 if failed == 0 and passed > 0 else 1)
