"""The Jupyter server configuration of ``make lab`` (loaded with ``--config``).

The chapters are committed without outputs (tests/test_notebooks_clean.py), and
JupyterLab saves, and autosaves, whatever the page shows. So every notebook this
server writes is written without outputs: ``strip_outputs`` runs before each save
and empties each code cell's outputs and execution count, drops JupyterLab's
per-cell execution timing and the saved widget state, and keeps everything else
(sources, cell tags, the mystnb figure metadata). The page keeps its outputs
while it is open; a notebook opened again shows none, as in the repository.

The hook is registered by a subclass of the server's default contents manager:
setting the ``pre_save_hook`` trait from a config file works too, but makes the
server log a spurious "Overriding existing pre_save_hook" warning.
"""

from jupyter_server.services.contents.largefilemanager import AsyncLargeFileManager


def strip_outputs(model, path=None, contents_manager=None, **kwargs):
    """Pre-save hook: the notebook in ``model`` loses its outputs, in place."""
    if model.get("type") != "notebook" or not isinstance(model.get("content"), dict):
        return
    nb = model["content"]
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
        cell.get("metadata", {}).pop("execution", None)  # JupyterLab's "record timing"
    nb.get("metadata", {}).pop("widgets", None)  # "save widget state automatically"


class OutputFreeContentsManager(AsyncLargeFileManager):
    """The server's default contents manager, with ``strip_outputs`` before every save."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.register_pre_save_hook(strip_outputs)


c = get_config()  # noqa: F821 (defined by the config loader)
c.ServerApp.contents_manager_class = OutputFreeContentsManager
