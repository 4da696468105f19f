#!/usr/bin/env bash
# Build a real ROS 1 stack for the integration tests (tests/integration/test_ros1.py): Debian's rosmaster,
# rospy, actionlib and message packages, plus rosbridge_suite 0.11.17, rosauth, vision_msgs and
# darknet_ros_msgs from the unmodified archives in ../shared/vendor/ros1 (Debian lacks them).
#
# Run as root. Idempotent: a second run with the same archives and script does nothing but check.
# No network beyond Debian's package archive. Nothing is installed into any Python environment:
# the nodes run with Debian's /usr/bin/python3 and find the sources through the env file written
# at the end ($PREFIX/env.sh), which the tests source.
#
#   tests/ros1/setup_ros1.sh [VENDOR_DIR] [PREFIX]
#   defaults: VENDOR_DIR = <repo>/../shared/vendor/ros1, PREFIX = $OBJSEARCH_ROS1 or /opt/objsearch-ros1
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
vendor="$(cd "${1:-$repo/../shared/vendor/ros1}" && pwd)"
prefix="${2:-${OBJSEARCH_ROS1:-/opt/objsearch-ros1}}"

# Debian 12 packages (docs/robot.md, "A real ROS 1 stack"): the *-msgs-dev ones carry the
# /usr/share/<pkg>/package.xml that rosbridge's roslib.load_manifest needs; libroscpp-dev,
# python3-gencpp, libssl-dev and g++ build rosauth's C++ node; python3-pil: rosbridge_library imports PIL
# (pngcompression) whether or not PNG is used.
packages=(ros-core python3-rospy python3-actionlib python3-actionlib-msgs python3-move-base-msgs
  python3-geometry-msgs python3-nav-msgs python3-visualization-msgs python3-std-msgs
  python3-sensor-msgs python3-tf2-msgs libnav-msgs-dev libsensor-msgs-dev libvisualization-msgs-dev
  libmove-base-msgs-dev libactionlib-msgs-dev libtf2-msgs-dev ros-geometry-msgs ros-sensor-msgs
  ros-std-msgs python3-tornado python3-bson python3-pymongo python3-autobahn python3-twisted
  python3-distutils python3-yaml python3-numpy python3-pil libroscpp-dev python3-gencpp libssl-dev g++)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup_ros1: apt-get install ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >/dev/null
  apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi

# The build is keyed by the archives and this script: same inputs, nothing to do.
key="$(cat "$vendor"/*.tar.gz "$0" | sha256sum | cut -c1-16)"
if [[ -f "$prefix/ready" && "$(cat "$prefix/ready")" == "$key" ]]; then
  echo "setup_ros1: $prefix is up to date" >&2
  exit 0
fi

py=/usr/bin/python3
build="$prefix.tmp.$$"
rm -rf "$build"
mkdir -p "$build/src" "$build/python" "$build/bin"
trap 'rm -rf "$build"' EXIT
for a in rosbridge_suite-0.11.17 rosauth-0.1.7 vision_msgs-noetic darknet_ros_msgs-1.1.5; do
  tar -xzf "$vendor/$a.tar.gz" -C "$build/src"
done
src="$build/src"
inc=(-Istd_msgs:/usr/share/std_msgs/msg -Igeometry_msgs:/usr/share/geometry_msgs/msg
  -Isensor_msgs:/usr/share/sensor_msgs/msg)

# genpy: message/service classes into OUT/<pkg>/{msg,srv}, as catkin would generate them.
gen() {  # gen PKG PKGDIR OUT
  local pkg="$1" dir="$2" out="$3" f
  local -a incs=("${inc[@]}" "-I$pkg:$dir/msg")
  if compgen -G "$dir/msg/*.msg" >/dev/null; then
    for f in "$dir"/msg/*.msg; do "$py" /usr/lib/genpy/genmsg_py.py -p "$pkg" -o "$out/$pkg/msg" "${incs[@]}" "$f"; done
    "$py" /usr/lib/genpy/genmsg_py.py --initpy -p "$pkg" -o "$out/$pkg/msg"
  fi
  if compgen -G "$dir/srv/*.srv" >/dev/null; then
    for f in "$dir"/srv/*.srv; do "$py" /usr/lib/genpy/gensrv_py.py -p "$pkg" -o "$out/$pkg/srv" "${incs[@]}" "$f"; done
    "$py" /usr/lib/genpy/gensrv_py.py --initpy -p "$pkg" -o "$out/$pkg/srv"
  fi
  [[ -f "$out/$pkg/__init__.py" ]] || touch "$out/$pkg/__init__.py"
}
rb="$src/rosbridge_suite"
gen rosapi "$rb/rosapi" "$rb/rosapi/src"  # next to rosapi's own Python package
gen rosbridge_msgs "$rb/rosbridge_msgs" "$build/python"
gen rosbridge_library "$rb/rosbridge_library" "$rb/rosbridge_library/src"
gen rosauth "$src/rosauth" "$build/python"
gen vision_msgs "$src/vision_msgs" "$build/python"
gen darknet_ros_msgs "$src/darknet_ros/darknet_ros_msgs" "$build/python"

# rosauth's C++ ros_mac_authentication node: gencpp header, then one g++ call.
"$py" /usr/lib/gencpp/gen_cpp.py -p rosauth -o "$build/include/rosauth" -e /usr/share/gencpp \
  "${inc[@]}" "$src/rosauth/srv/Authentication.srv"
g++ -O1 -o "$build/bin/ros_mac_authentication" "$src/rosauth/src/ros_mac_authentication.cpp" \
  -I"$build/include" $(pkg-config --cflags roscpp 2>/dev/null || true) \
  -lroscpp -lrosconsole -lroscpp_serialization -lrostime -lcpp_common -lboost_system -lcrypto

cat >"$build/env.sh" <<EOF
# Source this (bash) to run the ROS 1 test stack built by tests/ros1/setup_ros1.sh.
export OBJSEARCH_ROS1="$prefix"
export ROS_PACKAGE_PATH="$prefix/src:/usr/share"
export PYTHONPATH="$prefix/src/rosbridge_suite/rosbridge_library/src:$prefix/src/rosbridge_suite/rosbridge_server/src:$prefix/src/rosbridge_suite/rosapi/src:$prefix/python\${PYTHONPATH:+:\$PYTHONPATH}"
export PATH="$prefix/bin:\$PATH"
export ROS_PYTHON=/usr/bin/python3
EOF
echo "$key" >"$build/ready"
# The build happened in $build; the env file names $prefix, so swap it in whole.
rm -rf "$prefix"
mv "$build" "$prefix"
trap - EXIT
echo "setup_ros1: built $prefix" >&2
