"""MkDocs hooks of the user guide (mkdocs.yml): the command-line reference page, generated from the
argparse parsers at build time (tether_capture/tools/cli_reference.py), so that it cannot drift."""
from mkdocs.structure.files import File

from tether_capture.tools import cli_reference


def on_files(files, config):
    files.append(File.generated(config, cli_reference.PAGE, content=cli_reference.markdown()))
    return files
