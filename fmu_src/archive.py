"""The zip entries of the FMU and the SSP: regular files 0644, folders 0755 (zipfile's default for written
data is 0600 with no file type: unzipped by one user into a shared model folder, nobody else could read
modelDescription.xml)."""

import time
import zipfile

FILE_MODE, DIR_MODE = 0o100644, 0o040755


def zip_entry(name: str) -> zipfile.ZipInfo:
    """A deflated entry named ``name`` (a folder if it ends in '/'), stamped now, with FILE_MODE or DIR_MODE."""
    info = zipfile.ZipInfo(name, date_time=time.localtime()[:6])
    info.compress_type = zipfile.ZIP_DEFLATED
    folder = name.endswith("/")
    info.external_attr = ((DIR_MODE if folder else FILE_MODE) << 16) | (0x10 if folder else 0)
    return info
