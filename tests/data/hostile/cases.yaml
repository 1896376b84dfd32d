# Hostile inputs and the one line each must produce (tests/unit/test_hostile_inputs.py).
#
# Each case is a file: `file` (stored here, relative to this folder) or `make` (made by the
# test where it cannot be stored: a FIFO, a folder, a symlink loop, a file over the size bound,
# a non-UTF-8 name, a crafted .npz). `commands` are run, each in a subprocess:
#   offline:  python -m ebf_identifier offline CASE --out TMP/out
#   run:      python -m ebf_identifier run CASE --out TMP/out --no-report
#   report:   python -m ebf_identifier report CASE --out TMP/report
#   out:      python -m ebf_identifier offline spring_stiffness_step --out CASE  (CASE as --out)
#   reproduce_out: python -m ebf_identifier reproduce --out CASE --duration-scale 0.01
#   reproduce_doc: python -m ebf_identifier reproduce --doc CASE/x.md --out TMP/rep
# and each must print exactly one line on stderr, `ebf_identifier <command>: error: ...`
# matching `error` (a Python regex, searched), exit with `exit`, and show no traceback.
# Rules are general (the loader's bounds, the results' shape check), never per case: a new
# case that fails shows a rule that is missing.
cases:
  # --- scenarios: YAML that a loader must not expand or follow
  - {id: alias-bomb, file: scenarios/alias_bomb.yaml, commands: [offline, run], exit: 2,
     error: "anchor 'a': anchors and aliases are not allowed"}
  - {id: self-reference, file: scenarios/self_reference.yaml, commands: [offline, run], exit: 2,
     error: "anchors and aliases are not allowed"}
  - {id: merge-key, file: scenarios/merge_key.yaml, commands: [offline], exit: 2,
     error: "anchors and aliases are not allowed"}
  - {id: python-tag, file: scenarios/python_tag.yaml, commands: [offline, run], exit: 2,
     error: "invalid YAML.*could not determine a constructor"}
  - {id: huge-file, make: huge, commands: [offline, run], exit: 2,
     error: "over the bound|bytes"}
  # --- scenarios: not a parameter file
  - {id: empty, file: scenarios/empty.yaml, commands: [offline, run], exit: 2,
     error: "expected a ROS 2 parameter file"}
  - {id: comments-only, file: scenarios/comments_only.yaml, commands: [offline], exit: 2,
     error: "expected a ROS 2 parameter file"}
  - {id: scalar-document, file: scenarios/scalar.yaml, commands: [offline], exit: 2,
     error: "expected a ROS 2 parameter file.*str"}
  - {id: top-level-list, file: scenarios/top_list.yaml, commands: [offline], exit: 2,
     error: "expected a ROS 2 parameter file.*list"}
  - {id: list-for-ros-parameters, file: scenarios/list_for_map.yaml, commands: [offline, run],
     exit: 2, error: "ros__parameters: expected a map"}
  - {id: unknown-top-key, file: scenarios/unknown_top_key.yaml, commands: [offline], exit: 2,
     error: "unknown top-level key.*other_node"}
  - {id: tab-indent, file: scenarios/tab_indent.yaml, commands: [offline], exit: 2,
     error: "invalid YAML at line 2"}
  - {id: binary, file: scenarios/binary.yaml, commands: [offline, run], exit: 2,
     error: "not a text \\(UTF-8\\) file"}
  - {id: non-utf8-content, file: scenarios/non_utf8.yaml, commands: [offline], exit: 2,
     error: "not a text \\(UTF-8\\) file: byte 53"}
  - {id: nul-bytes, file: scenarios/nul_bytes.yaml, commands: [offline], exit: 2,
     error: "invalid YAML"}
  # --- scenarios: wrong types and values, named
  - {id: string-for-float, file: scenarios/wrong_type_string.yaml, commands: [offline, run],
     exit: 2, error: "simulation.dt: expected a float, got 'fast'"}
  - {id: map-for-float, file: scenarios/wrong_type_map_for_number.yaml, commands: [offline],
     exit: 2, error: "unknown parameter.*simulation.dt.value"}
  - {id: list-for-string, file: scenarios/list_for_string.yaml, commands: [offline], exit: 2,
     error: "plant.model: expected one of"}
  - {id: list-for-section, file: scenarios/list_for_section.yaml, commands: [offline], exit: 2,
     error: "unknown parameter"}
  - {id: scalar-for-list, file: scenarios/scalar_for_list.yaml, commands: [offline], exit: 2,
     error: "program.amplitude: expected a list of floats"}
  - {id: wrong-length, file: scenarios/wrong_length.yaml, commands: [offline], exit: 2,
     error: "program.amplitude: expected 1"}
  - {id: nan, file: scenarios/nan_dt.yaml, commands: [offline, run], exit: 2,
     error: "simulation.dt: expected a finite value > 0, got nan"}
  - {id: overflow, file: scenarios/overflow.yaml, commands: [offline], exit: 2,
     error: "program.amplitude: expected finite values"}
  - {id: negative-duration, file: scenarios/negative_duration.yaml, commands: [offline], exit: 2,
     error: "simulation.duration: expected a finite value > 0"}
  - {id: absurd-sample-count, file: scenarios/huge_duration.yaml, commands: [offline, run],
     exit: 2, error: "simulation.duration: expected at most .* samples"}
  - {id: unknown-model, file: scenarios/unknown_model.yaml, commands: [offline], exit: 2,
     error: "plant.model: expected one of .*'warp_drive'"}
  - {id: duplicate-key, file: scenarios/duplicate_key.yaml, commands: [offline], exit: 2,
     error: "plant.model"}
  # --- paths that are not regular files
  - {id: fifo, make: fifo, commands: [offline, run, report], exit: 2,
     error: "not a regular file|not a results file"}
  - {id: directory, make: dir, commands: [offline, run], exit: 2, error: "not a regular file"}
  - {id: symlink-loop, make: symlink_loop, commands: [offline, report], exit: 2,
     error: "no such file|not a file and not one of the shipped"}
  - {id: dangling-symlink, make: dangling, commands: [offline, report], exit: 2,
     error: "no such file|not a file and not one of the shipped"}
  - {id: missing, make: missing, commands: [offline, run, report], exit: 2,
     error: "no such file|not a file and not one of the shipped"}
  - {id: non-utf8-name, make: non_utf8_name, commands: [offline, report], exit: 2,
     error: "no such file|not a file and not one of the shipped"}
  # --- a file or folder where the other is expected, as the output
  - {id: file-as-out, make: plain_file, commands: [out, reproduce_out], exit: 2,
     error: "--out .*: exists and is not a folder"}
  - {id: file-as-doc-folder, make: plain_file, commands: [reproduce_doc], exit: 2,
     error: "--doc .*: .* is not a folder"}
  - {id: out-under-a-file, make: under_a_file, commands: [out], exit: 2,
     error: "--out .*: exists and is not a folder"}
  # --- results files (report)
  - {id: npz-empty, make: empty_npz, commands: [report], exit: 2,
     error: "not a results file \\(EOFError"}
  - {id: npz-text, make: text_npz, commands: [report], exit: 2, error: "not a results file"}
  - {id: npz-is-npy, make: npy_as_npz, commands: [report], exit: 2,
     error: "not a results file \\(ValueError: a single array"}
  - {id: npz-missing-keys, make: npz_missing_keys, commands: [report], exit: 2,
     error: "not a results file \\(KeyError: missing .*key"}
  - {id: npz-wrong-shape, make: npz_wrong_shape, commands: [report], exit: 2,
     error: "not a results file \\(ValueError: G: expected shape"}
  - {id: npz-strings-for-numbers, make: npz_strings, commands: [report], exit: 2,
     error: "not a results file \\(ValueError: .*expected numbers"}
  - {id: npz-no-samples, make: npz_no_samples, commands: [report], exit: 2,
     error: "not a results file \\(ValueError: no samples"}
  - {id: npz-bad-scenario, make: npz_alias_scenario, commands: [report], exit: 2,
     error: "its scenario.*anchors and aliases are not allowed"}
  - {id: npz-other-plant, make: npz_other_plant, commands: [report], exit: 2,
     error: "the data have \\(n, m\\) = \\(3, 1\\)"}
  - {id: npz-corrupt-zip, make: npz_corrupt, commands: [report], exit: 2,
     error: "not a results file"}
