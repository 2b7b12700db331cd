import sys
from pathlib import Path

# Tests import the scene builders (blend_scenes.procedural, ...) and the add-on from the checkout.
ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
