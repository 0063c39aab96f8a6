# `make lint` runs hadolint on the Dockerfile.
ignored:
  # postgresql-client comes from the base image's Debian release, whose security updates we want;
  # a pinned version would stop building once Debian replaces it
  - DL3008
