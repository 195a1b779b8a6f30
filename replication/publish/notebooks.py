"""Execution of the report notebooks with papermill, leaving stable, reviewable outputs."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import nbformat
import papermill
from jupyter_client import AsyncKernelManager

__all__ = ["READS", "NotebookFailed", "execute_notebook", "merged_streams", "notebook_paths", "notebook_reads"]

READS = ("runs", "sensitivity", "studies", "pilot", "tuning", "held_out", "confirmatory", "confirmatory_second")
"""What a notebook may declare that it reads (its metadata ``replication.reads``): the grid's runs of
the profile, the sensitivity study, the readings study, the pilot, the tuning, the held-out comparison,
the confirmatory study, the second one."""

KERNEL = "python3"
KERNEL_ARGUMENTS = ["--IPKernelApp.log_level=ERROR"]
"""The kernel's own log at errors only: ipykernel warns on every start that its local TCP connection is
not encrypted, which a report's reader need not see (the kernel listens on 127.0.0.1 only)."""


class QuietShutdownKernelManager(AsyncKernelManager):
    """jupyter_client's kernel manager (nbclient's default), less the SIGINT it sends a kernel just
    before asking it to shut down. A kernel that has run its notebook to the end has nothing to
    interrupt; interrupted anyway while it still finishes a message, ipykernel logs
    ``[IPKernelApp] ERROR | KeyboardInterrupt caught in kernel.``, a spurious error line in a
    successful regenerate. Interrupts at any other time (a user's, a restart's) go through; a kernel
    that does not shut down when asked is still killed after jupyter_client's ``shutdown_wait_time``."""

    async def _async_interrupt_kernel(self) -> None:  # what shutdown_kernel calls first (jupyter_client 8)
        if self.shutting_down:
            return
        await super()._async_interrupt_kernel()


@dataclass
class NotebookFailed(Exception):
    """A notebook raised: which notebook, which cell, what error; the failed copy is kept for reading."""

    notebook: Path
    cell: int | None
    error: str
    failed_copy: Path

    def __str__(self) -> str:
        where = f"cell {self.cell}" if self.cell is not None else "before any cell ran"
        return f"{self.notebook.name} failed in {where}: {self.error} (executed copy: {self.failed_copy})"


def notebook_paths(directory: str | Path) -> list[Path]:
    """The report notebooks of ``directory`` in execution order (their names start with a number)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"notebook directory {str(directory)!r} does not exist; run from the repository root")
    paths = sorted(p for p in directory.glob("[0-9]*.ipynb") if not p.name.endswith(".failed.ipynb"))
    if not paths:
        raise ValueError(f"no notebooks (NN_name.ipynb) in {str(directory)!r}")
    return paths


def notebook_reads(path: str | Path) -> list[str]:
    """The committed data a notebook declares it reads (metadata ``replication.reads``, some of
    :data:`READS`): what ``regenerate`` trains for it and lists as its artefacts' inputs."""
    reads = list(nbformat.read(str(path), as_version=4).metadata.get("replication", {}).get("reads", []))
    unknown = [r for r in reads if r not in READS]
    if unknown:
        raise ValueError(f"{path}: its metadata replication.reads names {unknown}; expected some of {list(READS)}")
    return reads


def _strip_volatile_metadata(notebook: nbformat.NotebookNode) -> None:
    """Drop timings and temporary paths so that re-executing on the same data changes nothing."""
    parameters = notebook.metadata.get("papermill", {}).get("parameters")
    notebook.metadata.pop("papermill", None)
    if parameters:
        notebook.metadata["papermill"] = {"parameters": parameters}
    for cell in notebook.cells:
        cell.metadata.pop("papermill", None)
        cell.metadata.pop("execution", None)
        if "injected-parameters" in cell.metadata.get("tags", []):
            cell.id = "injected-parameters"  # papermill draws a random id for the cell it adds
        if cell.cell_type == "code":
            cell.outputs = merged_streams(cell.outputs)


def merged_streams(outputs: list) -> list:
    """``outputs`` with adjacent stream outputs of the same stream joined into one: how a kernel splits
    its stdout into messages depends on timing (under load, one print can arrive in two), so that a
    rerun on the same data stores the same notebook."""
    merged: list = []
    for output in outputs:
        previous = merged[-1] if merged else None
        if (
            previous is not None
            and output.get("output_type") == "stream"
            and previous.get("output_type") == "stream"
            and previous.get("name") == output.get("name")
        ):
            previous["text"] = "".join(previous["text"]) + "".join(output["text"])
        else:
            merged.append(output)
    return merged


def execute_notebook(
    path: str | Path, parameters: dict[str, Any] | None = None, output: str | Path | None = None
) -> Path:
    """Execute ``path`` with papermill (in its own folder) and write it to ``output`` (default: in place).

    The result is written atomically: on failure the original notebook is left as it was, the
    executed copy goes to ``<name>.failed.ipynb`` beside it, and :class:`NotebookFailed` is raised.
    """
    path = Path(path).resolve()
    output = Path(output).resolve() if output is not None else path
    for stale in output.parent.glob(f".{output.stem}.*.ipynb"):  # left by a regenerate killed with -9
        stale.unlink(missing_ok=True)
    fd, tmp_name = tempfile.mkstemp(suffix=".ipynb", dir=output.parent, prefix=f".{output.stem}.")
    os.close(fd)
    tmp = Path(tmp_name)
    source = nbformat.read(path, as_version=4)  # an earlier run's injected parameters go: papermill
    source.cells = [c for c in source.cells if "injected-parameters" not in c.metadata.get("tags", [])]
    source.metadata.pop("papermill", None)
    try:  # injects this run's, if any
        papermill.execute_notebook(
            source,
            str(tmp),
            parameters=parameters or {},
            kernel_name=KERNEL,
            cwd=str(path.parent),
            progress_bar=False,
            extra_arguments=KERNEL_ARGUMENTS,
            kernel_manager_class=QuietShutdownKernelManager,
        )
    except papermill.PapermillExecutionError as err:
        failed = output.with_name(f"{output.stem}.failed.ipynb")
        os.replace(tmp, failed)
        raise NotebookFailed(path, err.cell_index, f"{err.ename}: {err.evalue}", failed) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    notebook = nbformat.read(tmp, as_version=4)
    _strip_volatile_metadata(notebook)
    nbformat.write(notebook, tmp)
    os.chmod(tmp, 0o644)  # mkstemp's 0600 is for secrets, not for a report
    os.replace(tmp, output)
    return output
