#!/usr/bin/env bash
# The project's environment, for your own shell or for one command.
#
#   source tools/env.sh            # then: python -m ebf_identifier ..., pytest, identifier ...
#   tools/env.sh CMD [ARGS...]     # run one command in it
#
# Sets what the PyPI ROS 2 wheels do not: AMENT_PREFIX_PATH (the project's install/ and the
# venv), LD_LIBRARY_PATH and PYTHONPATH for the built interface package, PATH with the venv
# and the node executables (install/lib/ebf_identifier). Security defaults, unless already
# set: discovery limited to this machine, ROS domain 47 and, with LOCALHOST discovery, the
# Fast DDS profile config/fastdds/localhost_only.xml (UDP on loopback only; set
# FASTRTPS_DEFAULT_PROFILES_FILE= empty to turn it off). See docs/failure.md, "The network".
_ebf_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
_ebf_venv=${EBF_VENV:-$_ebf_root/.venv}
if [ ! -x "$_ebf_venv/bin/python" ] || [ ! -d "$_ebf_root/install" ]; then
  echo "tools/env.sh: run 'make setup' first (no $_ebf_venv or install/)" >&2
else
  _ebf_py=$("$_ebf_venv/bin/python" -c 'import sys; print("python%d.%d" % sys.version_info[:2])')
  export VIRTUAL_ENV=$_ebf_venv
  export PATH=$_ebf_venv/bin:$_ebf_root/install/bin:$_ebf_root/install/lib/ebf_identifier:$PATH
  export AMENT_PREFIX_PATH=$_ebf_root/install:$_ebf_venv
  export CMAKE_PREFIX_PATH=$_ebf_root/install:$_ebf_venv
  export LD_LIBRARY_PATH=$_ebf_root/install/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
  # the interface package's Python module, and the symlinked develop build of this package
  # (its egg-info is what the console scripts in install/lib/ebf_identifier look up)
  export PYTHONPATH=$_ebf_root/install/lib/$_ebf_py/site-packages:$_ebf_root/build/colcon/ebf_identifier
  export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
  export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-47}
  if [ -n "${FASTRTPS_DEFAULT_PROFILES_FILE+set}" ] && [ -z "$FASTRTPS_DEFAULT_PROFILES_FILE" ]; then
    unset FASTRTPS_DEFAULT_PROFILES_FILE      # set empty: no profile (Fast DDS logs an error for '')
  elif [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = LOCALHOST ] && [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE+set}" ]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE=$_ebf_root/config/fastdds/localhost_only.xml
  fi
  export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
  unset _ebf_py
fi
unset _ebf_venv
if [ "${BASH_SOURCE[0]}" = "$0" ] && [ $# -gt 0 ]; then
  unset _ebf_root
  exec "$@"
fi
unset _ebf_root
