__version__ = "0.1.0"
# Bumped whenever a saved model bundle's layout changes; bundles of another format version are refused.
BUNDLE_FORMAT_VERSION = 1
