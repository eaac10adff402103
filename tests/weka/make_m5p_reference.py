"""Writes tests/fixtures/m5p_weka_reference.json: WEKA M5P's predictions that the model tree must equal.

Two training sets (piecewise linear in 3 inputs; Friedman's first function of 6 inputs), each
fitted under the option sets of OPTIONS, predicted on a test set. Needs java, the WEKA jar and
the jars WEKA's LinearRegression uses, e.g.

    for a in com.googlecode.matrix-toolkits-java:mtj:1.0.4 com.googlecode.netlib-java:netlib-java:1.1 \\
             com.github.fommil.netlib:core:1.1.2 com.github.fommil:jniloader:1.1 \\
             net.sourceforge.f2j:arpack_combined_all:0.1 nz.ac.waikato.cms.weka.thirdparty:bounce:0.18; do
        mvn -q dependency:copy -Dartifact=$a -DoutputDirectory=/tmp/weka-jars; done
    .venv/bin/python tests/weka/make_m5p_reference.py .deps/weka/weka-stable-3.8.7.jar /tmp/weka-jars/*.jar
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
OUT = HERE.parent / "fixtures" / "m5p_weka_reference.json"
OPTIONS = [[], ["-U"], ["-N"], ["-R"], ["-M", "10"], ["-N", "-U"]]


def piecewise(rng, n):
    X = rng.uniform(0, 10, size=(n, 3))
    y = np.where(X[:, 0] < 5, 2 * X[:, 0], 20 - 2 * X[:, 0]) + 0.5 * X[:, 1]
    return X, y + rng.normal(0, 0.3, n)


def friedman(rng, n):
    X = rng.uniform(0, 1, size=(n, 6))
    y = 10 * np.sin(np.pi * X[:, 0] * X[:, 1]) + 20 * (X[:, 2] - 0.5) ** 2 + 10 * X[:, 3] + 5 * X[:, 4]
    return X, y + rng.normal(0, 0.5, n)


def write_arff(path, X, y):
    lines = ["@relation reference"] + [f"@attribute x{j} numeric" for j in range(X.shape[1])]
    lines += ["@attribute y numeric", "@data"]
    lines += [",".join(repr(float(v)) for v in [*row, target]) for row, target in zip(X, y, strict=True)]
    Path(path).write_text("\n".join(lines) + "\n")


def weka_predictions(classpath, train, test, options):
    output = subprocess.run(["java", "-cp", classpath, str(HERE / "M5PPredictions.java"), train, test, *options],
                            capture_output=True, text=True, check=True).stdout
    return [float(line) for line in output.split()]


def main(jars):
    classpath = ":".join(jars)
    rng = np.random.default_rng(20240601)
    datasets, fits = {}, []
    with tempfile.TemporaryDirectory() as folder:
        for name, make in [("piecewise", piecewise), ("friedman", friedman)]:
            # four decimals: the file holds exactly the numbers WEKA read, and some inputs tie
            (X, y), (X_test, y_test) = [np.round(part, 4) for part in make(rng, 150)], make(rng, 40)
            X_test = np.round(X_test, 4)
            train, test = f"{folder}/{name}-train.arff", f"{folder}/{name}-test.arff"
            write_arff(train, X, y)
            write_arff(test, X_test, y_test)
            datasets[name] = {"X": X.tolist(), "y": y.tolist(), "X_test": X_test.tolist()}
            fits += [{"data": name, "weka_options": options,
                      "predictions": weka_predictions(classpath, train, test, options)} for options in OPTIONS]
    OUT.write_text(json.dumps({"weka": "3.8.7", "datasets": datasets, "fits": fits}) + "\n")
    print(f"wrote {OUT}: {len(fits)} fits")


if __name__ == "__main__":
    main(sys.argv[1:])
