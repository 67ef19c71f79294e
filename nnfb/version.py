__version__ = "0.1.0"
# Bumped whenever a saved model bundle's layout changes. Format 2 (manifest.json signed, nn.npz) is read; format 1
# (nn.pt, hashes in metadata.json) is refused with the command that converts it (python -m nnfb convert-model).
BUNDLE_FORMAT_VERSION = 2
