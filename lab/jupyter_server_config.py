"""The Jupyter server configuration of ``make lab`` (loaded with ``--config``).

Every notebook this server writes, autosaves included, is written without outputs
(the chapters are committed without them): ``strip_outputs`` runs before each save,
registered by a subclass of the default contents manager (setting ``pre_save_hook``
from a config file makes the server log a spurious warning). A quiet start: the
lab's settings directory is lab/settings, whose overrides.json turns the news feed
(and its consent toast) and the update check off in the page, and lays every cell of a
notebook out at once (windowing off), so a link to a heading lands on it; the server
fetches no news and checks for no update.
"""

import pathlib

from jupyter_server.services.contents.largefilemanager import AsyncLargeFileManager

HERE = pathlib.Path(__file__).resolve().parent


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
c.LabApp.app_settings_dir = str(HERE / "settings")
c.LabApp.news_url = None
c.LabApp.check_for_updates_class = "jupyterlab.NeverCheckForUpdate"
