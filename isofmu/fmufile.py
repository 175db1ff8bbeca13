"""Reading an FMU file: its model description, parsed once per call from the zip.

Every tool that looks inside an ``.fmu`` (the build's staleness check, the scenario runners'
``--fmu`` check and summary, the SSP writer, the cross-check export, the benchmark FMU) reads it
through ``model_description`` so that a missing, truncated or non-FMU file fails the same way.
"""

import zipfile
from xml.etree import ElementTree as ET


class NotAnFmu(ValueError):
    """The file is not a readable FMU (no zip, or no parsable modelDescription.xml)."""


def model_description(path):
    """The parsed ``modelDescription.xml`` of the FMU at ``path`` (an ElementTree root)."""
    try:
        with zipfile.ZipFile(path) as z:
            return ET.fromstring(z.read("modelDescription.xml"))
    except (zipfile.BadZipFile, KeyError, OSError, ET.ParseError, ValueError) as err:
        raise NotAnFmu(f"{path}: not an FMU (no readable modelDescription.xml: {err})") from None


def fmu_info(path):
    """The identity of an FMU for summaries: path, GUID, version, generation tool, model name."""
    root = model_description(path)
    return {"path": str(path), "guid": root.get("guid"), "version": root.get("version"),
            "generation_tool": root.get("generationTool"), "model_name": root.get("modelName")}
