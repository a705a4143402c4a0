"""The critic's prompts: text files in ``prompts/`` with named ``${field}`` slots.

Every slot must be filled (a missing one is an error, not an empty string), so a prompt edit that
adds a field cannot silently render with a hole. Users can point ``prompt_dir`` at their own copy
of the folder to adapt the prompts to their robot.
"""

from __future__ import annotations

import functools
import string
from pathlib import Path

from olaf.errors import OlafError

PROMPT_DIR = Path(__file__).with_name("prompts")


@functools.cache
def _read(directory: str, name: str) -> str:
    path = Path(directory) / f"{name}.txt"
    if not path.exists():
        raise OlafError(f"prompt {name!r} not found: {path}")
    return path.read_text().strip("\n")


class Prompts:
    def __init__(self, directory: str | Path = PROMPT_DIR) -> None:
        self.directory = str(directory)

    def raw(self, name: str) -> str:
        return _read(self.directory, name)

    def render(self, name: str, **fields: object) -> str:
        template = string.Template(self.raw(name))
        try:
            return template.substitute({k: str(v) for k, v in fields.items()})
        except KeyError as exc:
            raise OlafError(f"prompt {name!r} needs field {exc.args[0]!r}") from None
        except ValueError as exc:
            raise OlafError(f"prompt {name!r} is malformed: {exc}") from None

    def shared(self) -> dict[str, str]:
        """The fragments that other prompts embed."""
        return {"manual": self.raw("manual"), "gripper_notes": self.raw("gripper_notes"),
                "pointers": self.raw("pointers")}
