"""Where the package's data files (``urdf/``, ``config/``) are, in a source tree or an install."""
import sys
from pathlib import Path

PACKAGE = 'hexapod_hormone'


def share_dirs():
    """Candidate roots, most specific first: the source tree, then ``<prefix>/share/<pkg>``."""
    here = Path(__file__).resolve().parents[2]  # repository root when run from source
    roots = [here]
    try:
        from ament_index_python.packages import get_package_share_directory
        roots.append(Path(get_package_share_directory(PACKAGE)))
    except (ImportError, LookupError, ValueError, OSError):
        pass
    roots.append(Path(sys.prefix) / 'share' / PACKAGE)
    return roots


def share_file(*parts):
    """Path of a shipped data file, e.g. ``share_file('urdf', 'hexapod.urdf')``."""
    for root in share_dirs():
        candidate = root.joinpath(*parts)
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{"/".join(parts)} not found under {", ".join(map(str, share_dirs()))}')
