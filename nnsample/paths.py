"""The repository root, defined once: results, figures and the paper's data are anchored on it."""

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
