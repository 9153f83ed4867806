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
        if case.find("failure") is not None or case.find("error") is not None:
            failed += 1
            print(f"FAILED: {case.get('classname')}.{case.get('name')}  ({path})")
        elif case.find("skipped") is not None or case.get("status") == "notrun":
            skipped += 1
        elif not wrapper:
            passed += 1
print(f"{passed} passed, {failed} failed" + (f", {skipped} skipped" if skipped else ""))
sys.exit(0 if failed == 0 and passed > 0 else 1)
