"""The renderer's errors: bad input names the file, the place and the problem; a broken picture rule says which."""
from pathlib import Path


class InputError(ValueError):
    def __init__(self, path: str | Path, problem: str, where: str | None = None) -> None:
        self.path, self.problem, self.where = str(path), problem, where
        place = f"{self.path}, {where}" if where else self.path
        super().__init__(f"{place}: {problem}")

    def __reduce__(self):
        # Rebuilt from its parts, so that it survives the trip back from a render worker process.
        return type(self), (self.path, self.problem, self.where)


class RenderError(RuntimeError):
    """A rule of the picture was broken while rendering (e.g. the head entered the frame): a defect, not bad input."""
