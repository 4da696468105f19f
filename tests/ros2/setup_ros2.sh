#!/usr/bin/env bash
# Build a real ROS 2 jazzy stack for the integration tests (tests/integration/test_ros2.py): PyPI's
# ros-jazzy-* wheels (rclpy, rmw_fastrtps_cpp, the message packages) in a venv of the stack's own, the
# unmodified rosbridge_suite 2.1.0 (rosbridge_websocket + rosapi, run from its sources), and the
# interface packages no registry carries (rosapi_msgs, rosbridge_msgs, nav2_msgs' NavigateToPose,
# vision_msgs, tf2_msgs' TFMessage), built with the PyPI ament_cmake + rosidl wheels (tests/ros2/interfaces/CMakeLists.txt) and Debian's
# cmake and g++. The archives are ../shared/vendor/ros2's (its README says what it took).
#
# Idempotent: a second run with the same inputs (archives, this script, tests/ros2's requirements,
# CMakeLists, shim and DDS profile) only checks the stamp. Run as root where cmake/g++ are missing
# (apt-get installs them). Writes $PREFIX/env.sh, which the tests and a shell source.
#
#   tests/ros2/setup_ros2.sh [VENDOR_DIR] [PREFIX]
#   defaults: VENDOR_DIR = <repo>/../shared/vendor/ros2, PREFIX = $OBJSEARCH_ROS2_PREFIX or /opt/objsearch-ros2
#   OBJSEARCH_ROS2_PYTHON: the interpreter of the stack's venv (default python3; 3.11 or 3.12, the wheels' ABIs)
set -euo pipefail
t0=$SECONDS
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
vendor="$(cd "${1:-$repo/../shared/vendor/ros2}" && pwd)"
prefix="${2:-${OBJSEARCH_ROS2_PREFIX:-/opt/objsearch-ros2}}"
py="${OBJSEARCH_ROS2_PYTHON:-python3}"

missing=()
command -v cmake >/dev/null || missing+=(cmake)
command -v g++ >/dev/null || missing+=(g++)
command -v make >/dev/null || missing+=(make)
if ((${#missing[@]})); then
  echo "setup_ros2: apt-get install ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >/dev/null
  apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi

# The build is keyed by every input: same inputs, nothing to do.
key="$({ cat "$vendor"/*.tar.gz "$0" "$here/requirements.txt" "$here/fastdds_loopback.xml" \
  "$here/interfaces/CMakeLists.txt"; find "$here/shim" -name '*.py' | sort | xargs cat; "$py" -VV; } | sha256sum | cut -c1-16)"
if [[ -f "$prefix/ready" && "$(cat "$prefix/ready")" == "$key" ]]; then
  echo "setup_ros2: $prefix is up to date ($(( SECONDS - t0 )) s)" >&2
  exit 0
fi

# Built in place (a venv and CMake's install trees name their absolute paths, so no build-then-move):
# the stamp is written last, and a build cut short is started again from nothing.
rm -rf "$prefix"
mkdir -p "$prefix/src" "$prefix/build"
venv="$prefix/venv"
"$py" -m venv "$venv"
# (pip's notes on this machine's local find-links/extra indexes lacking a name are noise here)
quiet() { grep -v '^WARNING: Location' >&2 || true; }
"$venv/bin/python" -m pip install -q --upgrade pip 2> >(quiet)
"$venv/bin/pip" install -q -r "$here/requirements.txt" 2> >(quiet)
echo "setup_ros2: wheels installed ($(( SECONDS - t0 )) s)" >&2
pyver="$("$venv/bin/python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
tag="cp${pyver/./}-cp${pyver/./}"
site="$venv/lib/python$pyver/site-packages"
pyinc="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"

# The wheels were built in manylinux's /opt/python/cpXY-cpXY: their CMake exports name its include
# directory, numpy's headers and its prefix. Point them at this interpreter and venv.
grep -rlZ "/opt/python/$tag" "$venv/share" | xargs -0 -r sed -i \
  -e "s#/opt/python/$tag/include/python$pyver#$pyinc#g" \
  -e "s#/opt/python/$tag/lib/python$pyver/site-packages#$site#g" \
  -e "s#/opt/python/$tag#$venv#g"

# The wheels link the RMW in statically and load it by name: rmw_implementation dlopens
# librmw_implementation.so's stand-in, which is the Fast DDS one here.
ln -sf librmw_fastrtps_cpp.so "$venv/lib/librmw_implementation.so"

ldpath="$venv/lib$(for d in "$site"/ros_*.libs; do printf ':%s' "$d"; done)"
libpython="$("$venv/bin/python" -c 'import sysconfig, os; print(os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")))')"
preload=""
# rclpy's extension needs libpython's symbols: where the interpreter is not linked to it (a static
# build), preload the shared one
if ! ldd "$(readlink -f "$venv/bin/python")" | grep -q libpython && [[ -f "$libpython" ]]; then
  preload="$libpython"
fi

tar -xzf "$vendor/rosbridge_suite-2.1.0.tar.gz" -C "$prefix/src"
tar -xzf "$vendor/nav2_msgs-jazzy.tar.gz" -C "$prefix/src"
tar -xzf "$vendor/interface-definitions.tar.gz" -C "$prefix/src"
rb="$prefix/src/rosbridge_suite-2.1.0"
cp "$here/fastdds_loopback.xml" "$prefix/fastdds_loopback.xml"
cp -r "$here/shim" "$prefix/shim"

cat >"$prefix/env.sh" <<EOF
# Source this (bash) to run the ROS 2 test stack built by tests/ros2/setup_ros2.sh.
export OBJSEARCH_ROS2_PREFIX="$prefix"
export PATH="$venv/bin:\$PATH"
export LD_LIBRARY_PATH="$ldpath\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
${preload:+export LD_PRELOAD="$preload\${LD_PRELOAD:+:\$LD_PRELOAD}"}
export AMENT_PREFIX_PATH="$venv"
export CMAKE_PREFIX_PATH="$venv"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# the wheels' .pth re-executes python to set LD_LIBRARY_PATH unless told it is done (set above)
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
# rosbridge_suite's Python packages from its sources, and rosapi's ros2cli imports (tests/ros2/shim)
export PYTHONPATH="$rb/rosbridge_library/src:$rb/rosbridge_server/src:$rb/rosapi/src:$prefix/shim\${PYTHONPATH:+:\$PYTHONPATH}"
# DDS on the loopback only: one UDPv4 transport whitelisting 127.0.0.1, builtin transports off.
# The wheels' Fast DDS is 2.14, which reads FASTRTPS_DEFAULT_PROFILES_FILE (FASTDDS_... is 3.x's
# name; both are set). Never ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: with it rmw_fastrtps 8.4.3
# binds 0.0.0.0 and the machine's own address whatever the profile says (docs/testing.md).
export FASTRTPS_DEFAULT_PROFILES_FILE="$prefix/fastdds_loopback.xml"
export FASTDDS_DEFAULT_PROFILES_FILE="$prefix/fastdds_loopback.xml"
unset ROS_AUTOMATIC_DISCOVERY_RANGE ROS_STATIC_PEERS ROS_LOCALHOST_ONLY
export ROS_DOMAIN_ID="\${ROS_DOMAIN_ID:-57}"
EOF

# shellcheck disable=SC1091
source "$prefix/env.sh"
export PATH="$venv/bin:$PATH"

# No build type: no optimisation flags, the quickest compile (the generated code only copies fields).
# BUILD_TESTING off: no tests or linters of the packages. Two packages build at a time, each -j1 (CI's
# machine has two cores): rosidl's code generation is one single-threaded Python process per
# package, and the other package's compile overlaps it.
build() {  # build NAME SRCDIR [cmake args...]: configure, make -j1, install into the venv
  local name="$1" src="$2"
  shift 2
  local b="$prefix/build/$name"
  cmake -S "$src" -B "$b" -DCMAKE_INSTALL_PREFIX="$venv" -DCMAKE_PREFIX_PATH="$venv" \
    -DCMAKE_BUILD_TYPE= -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$venv/bin/python" \
    -DPython3_FIND_VIRTUALENV=ONLY "$@" >"$b.log" 2>&1 || { tail -40 "$b.log" >&2; exit 1; }
  cmake --build "$b" -j1 >>"$b.log" 2>&1 || { tail -40 "$b.log" >&2; exit 1; }
  cmake --install "$b" >>"$b.log" 2>&1 || { tail -40 "$b.log" >&2; exit 1; }
  echo "setup_ros2: built $name ($(( SECONDS - t0 )) s)" >&2
}

# A package made from definitions alone: its files, a package.xml, our generic CMakeLists.
iface() {  # iface NAME DEFDIR DEPS(;-separated) FILES(;-separated, relative to DEFDIR)
  local name="$1" def="$2" deps="$3" files="$4" s="$prefix/src/$1-pkg" f d
  mkdir -p "$s"
  IFS=';' read -ra fl <<<"$files"
  for f in "${fl[@]}"; do mkdir -p "$s/$(dirname "$f")"; cp "$def/$f" "$s/$f"; done
  cp "$here/interfaces/CMakeLists.txt" "$s/CMakeLists.txt"
  if [[ -f "$def/package.xml" ]]; then
    cp "$def/package.xml" "$s/package.xml"
  else
    {
      echo '<?xml version="1.0"?>'
      echo '<package format="3">'
      echo "  <name>$name</name><version>0.0.0</version>"
      echo "  <description>$name's definitions, for objsearch's ROS 2 test stack</description>"
      echo '  <maintainer email="none@example.invalid">objsearch tests</maintainer><license>Apache-2.0</license>'
      echo '  <buildtool_depend>ament_cmake</buildtool_depend><buildtool_depend>rosidl_default_generators</buildtool_depend>'
      IFS=';' read -ra dl <<<"$deps"
      for d in "${dl[@]}"; do echo "  <depend>$d</depend>"; done
      echo '  <exec_depend>rosidl_default_runtime</exec_depend>'
      echo '  <member_of_group>rosidl_interface_packages</member_of_group>'
      echo '  <export><build_type>ament_cmake</build_type></export>'
      echo '</package>'
    } >"$s/package.xml"
  fi
  build "$name" "$s" -DOBJSEARCH_IFACE_PKG="$name" -DOBJSEARCH_IFACE_DEPS="$deps" -DOBJSEARCH_IFACE_FILES="$files"
}

# Two lanes, each package alone in its own (none needs another of these five): rosapi_msgs (24
# services, rosapi imports them all) takes about as long as the four others together.
lane_a() {
  # rosbridge_suite's interface packages, with their own CMakeLists
  build rosapi_msgs "$rb/rosapi_msgs"
}
lane_b() {
  build rosbridge_msgs "$rb/rosbridge_msgs"
  # nav2_msgs: the one action serve-robot drives (its own CMakeLists needs nav2_common and geographic_msgs)
  iface nav2_msgs "$prefix/src/nav2_msgs-jazzy/nav2_msgs" "builtin_interfaces;geometry_msgs;action_msgs" \
    "action/NavigateToPose.action"
  # vision_msgs: Detection2DArray and what it is made of, not the other 9 messages
  iface vision_msgs "$prefix/src/vision_msgs-4.1.1-msg" "std_msgs;geometry_msgs" \
    "msg/Detection2DArray.msg;msg/Detection2D.msg;msg/ObjectHypothesisWithPose.msg;msg/ObjectHypothesis.msg;msg/BoundingBox2D.msg;msg/Pose2D.msg;msg/Point2D.msg"
  iface tf2_msgs "$prefix/src/tf2_msgs-msg" "geometry_msgs" "msg/TFMessage.msg"
}
lane_a & pa=$!
lane_b & pb=$!
ok=1
wait "$pa" || ok=0
wait "$pb" || ok=0
((ok)) || { echo "setup_ros2: an interface package failed to build (above; logs in $prefix/build)" >&2; exit 1; }
rm -rf "$prefix/build"

# A smoke test before the stamp: every package rosbridge and the tests import, in the stack's env
"$venv/bin/python" -c '
import rclpy, rosbridge_library.rosbridge_protocol, rosbridge_server, rosapi.proxy, rosapi.params
from nav2_msgs.action import NavigateToPose
from vision_msgs.msg import Detection2DArray
from tf2_msgs.msg import TFMessage
from rosapi_msgs.srv import TopicType
from rosbridge_msgs.msg import ConnectedClients
' >/dev/null
echo "$key" >"$prefix/ready"
echo "setup_ros2: built $prefix in $(( SECONDS - t0 )) s" >&2
