"""Shared test fixtures (phase 1 of the re-layout: the coarse model helper stays importable)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
