"""Cross-check: the Python reader (weights_format/mmism_weights.py) gives the C++ reader's
verdict on every case file the C++ test wrote (hostile table and bit-flipped files), with the
same file / tensor / problem in its messages for the hostile table.

Usage: check_python_reader.py CASE_DIR"""
import json
import os
import sys

import mmism_weights as mw


def main():
    d = sys.argv[1]
    failures = []
    with open(os.path.join(d, "hostile.json")) as f:
        hostile = json.load(f)
    with open(os.path.join(d, "flips.json")) as f:
        flips = json.load(f)
    for case in hostile + flips:
        path = os.path.join(d, case["file"])
        with open(path, "rb") as f:
            data = f.read()
        src = os.path.basename(path)
        try:
            mw.parse(data, src)
            mw.load(path)
            ok, msg = True, ""
        except mw.WeightsError as e:
            ok, msg = False, str(e)
        except Exception as e:  # anything but WeightsError is a reader bug
            failures.append(f"{case['file']}: {type(e).__name__}: {e}")
            continue
        if ok != case["valid"]:
            failures.append(f"{case['file']}: C++ says {'valid' if case['valid'] else 'invalid'}, Python "
                            f"{'accepts' if ok else 'rejects: ' + msg}")
            continue
        if not ok:
            if not msg.startswith(src + ": "):
                failures.append(f"{case['file']}: message does not start with the file name: {msg}")
            if case.get("tensor") and f"'{case['tensor']}" not in msg:
                failures.append(f"{case['file']}: message does not name tensor {case['tensor']}: {msg}")
            if case.get("problem") and case["problem"] not in msg:
                failures.append(f"{case['file']}: message lacks '{case['problem']}': {msg}")
    for f in failures:
        print("FAIL", f)
    print(f"{len(hostile)} hostile, {len(flips)} bit-flip cases, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
