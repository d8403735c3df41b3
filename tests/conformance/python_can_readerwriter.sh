#!/usr/bin/env bash
# python-can's own ReaderWriterTest (test/logformats_test.py of the installed python-can version, every
# flag strict but comments, which a binary format cannot keep) run against the .mcap plug-in. python-can
# ships its tests only in the sdist: it is fetched from the package index into a temporary directory,
# used there and removed. Run by hand with the bench's venv active:  bash tests/conformance/python_can_readerwriter.sh
set -euo pipefail
python=$(realpath "$(command -v "${PYTHON:-python}")" --no-symlinks)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
version=$("$python" -c "import can; print(can.__version__)")
"$python" -m pip download -q --no-deps --no-binary :all: "python-can==$version" -d "$work"
tar -xzf "$work"/python_can-"$version".tar.gz -C "$work"
"$python" -m pip install -q parameterized  # what python-can's test module imports
suite="$work/python_can-$version/test"
# python-can deletes the base class at the end of its module so that unittest does not run it bare
sed 's/^del ReaderWriterTest$//' "$suite/logformats_test.py" > "$suite/readerwriter_base.py"
cat > "$suite/test_mcap_readerwriter.py" <<'PY'
import can
import can.io.logger
import can.io.player

from .readerwriter_base import ReaderWriterTest

can.io.logger._update_writer_plugins()
can.io.player._update_reader_plugins()


class TestMcapFileFormat(ReaderWriterTest):
    def _setup_instance(self):
        super()._setup_instance_helper(
            can.io.MESSAGE_WRITERS[".mcap"], can.io.MESSAGE_READERS[".mcap"], binary_file=True,
            check_remote_frames=True, check_error_frames=True, check_fd=True, check_comments=False,
            test_append=True, allowed_timestamp_delta=0.0, preserves_channel=True, assert_file_closed=True)
PY
cd "$work/python_can-$version"
"$python" -m pytest -q -p no:cacheprovider -c /dev/null --rootdir . test/test_mcap_readerwriter.py  # not its tox.ini: it asks for plug-ins the bench has no use for
