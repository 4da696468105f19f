"""What rosapi's stringify_field_types.py calls of rosidl_runtime_py (see ../README.md)."""

import os

from ament_index_python.packages import get_package_share_directory


def get_interface_path(interface_name):
    """share/PKG/msg/Name.msg (or .srv, .action, .idl) for 'PKG/msg/Name'; the .idl when the name
    has no extension and no other file exists."""
    pkg, _, rest = interface_name.partition("/")
    path = os.path.join(get_package_share_directory(pkg), rest)
    if os.path.splitext(rest)[1]:
        return path
    for ext in (".msg", ".srv", ".action", ".idl"):
        if os.path.exists(path + ext):
            return path + ext
    return path + ".idl"
