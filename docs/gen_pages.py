"""Pages generated when the docs are built (mkdocs-gen-files): the command-line
reference from the parser and the scenario-file reference from the dataclasses, so
neither can drift from the code."""

from pathlib import Path

import mkdocs_gen_files

from bvphys.cli.reference import api_reference, cli_reference, documented_modules
from bvphys.io.scenario_doc import scenario_reference

with mkdocs_gen_files.open("cli.md", "w") as fh:
    fh.write(cli_reference())
with mkdocs_gen_files.open("scenario-files.md", "w") as fh:
    fh.write(scenario_reference())
with mkdocs_gen_files.open("reference/api.md", "w") as fh:
    fh.write(api_reference(documented_modules(Path(__file__).parent / "reference")))
