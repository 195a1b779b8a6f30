"""The test suite writes only to temporary folders (issue 12): run last (the root conftest orders it)."""


def test_the_suite_leaves_the_working_tree_as_it_found_it(working_tree_changes):
    changed = working_tree_changes()
    assert not changed, "the test suite changed the working tree:\n" + "\n".join(changed)
