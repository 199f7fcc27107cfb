# shellcheck shell=bash
# Environment for running forestcl and its tests, sourced by the scripts.
# Open MPI refuses root without these and more ranks than cores without oversubscription
# (docs/platform.md); binding off lets rayon and PoCL use every core of a rank.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
export OMPI_MCA_hwloc_base_binding_policy=none
export OMPI_MCA_btl_vader_single_copy_mechanism=none
