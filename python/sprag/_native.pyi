# Types of the extension module built from python/src/lib.rs (the package `sprag` wraps it).
from pathlib import Path
from typing import Any, Callable

ENGINE_VERSION: str

class StudyError(ValueError):
    problems: list[tuple[str, int, str, str]]

class SpecError(ValueError): ...
class WorkflowError(RuntimeError): ...

class Study:
    @property
    def path(self) -> Path: ...
    @property
    def name(self) -> str: ...
    @property
    def unit_reading(self) -> str: ...
    @property
    def objectives(self) -> list[str]: ...
    @property
    def long_types(self) -> list[str]: ...
    def design(self, spec: str) -> tuple[str, str]: ...

def load_study(path: str) -> Study: ...
def statics(study: Study) -> dict[str, Any]: ...
def simulate(
    study: Study, design: str, trace: bool = False
) -> tuple[dict[str, Any], list[tuple[str, list[float]]] | None]: ...
def liftoff(study: Study, design: str) -> dict[str, Any]: ...
def evaluate(
    study: Study,
    designs: list[str],
    cache_dir: str | None = None,
    no_cache: bool = False,
    jobs: int = 0,
) -> tuple[list[dict[str, Any]], list[str]]: ...
def run(
    path: str,
    out: str | None = None,
    cache_dir: str | None = None,
    no_cache: bool = False,
    jobs: int = 0,
    quiet: bool = True,
    strategy: str | None = None,
    seed: int | None = None,
    dispatch: Callable[[list[str], StopFlag], list[str]] | None = None,
    worker_jobs: int = 1,
) -> dict[str, Any]: ...
def run_task(request: str) -> str: ...

class StopFlag:
    def is_set(self) -> bool: ...
