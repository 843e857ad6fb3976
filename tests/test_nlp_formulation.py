"""Formulation files: the shipped ones, strict validation naming file and key."""

from __future__ import annotations

import dataclasses

import pytest

from cxopt.errors import FormulationError
from cxopt.nlp.formulation import formulation_names, load_formulation
from cxopt.paths import formulations_dir


def test_shipped_formulations_load_and_have_their_page():
    names = formulation_names()
    assert {"optimal", "adequate", "free_contacts"} <= set(names)
    for name in names:
        form = load_formulation(name)
        assert form.name == name and form.description
        assert (formulations_dir() / f"{name}.md").is_file(), f"{name}.md is missing"
    assert load_formulation("optimal").quality == "objective"
    assert load_formulation("adequate").quality == "constraint"
    assert load_formulation("free_contacts").free_contacts
    sqp, adequate = load_formulation("adequate_sqp"), load_formulation("adequate")
    assert sqp.solver == "sqp" and sqp.sqp["qpsol"] == "proxqp" and adequate.solver == "ipopt"
    assert sqp.key == adequate.key                   # one compiled programme: only the solver differs
    assert dataclasses.replace(sqp, name="adequate", description=adequate.description, path=adequate.path,
                               solver="ipopt", sqp={}) == adequate


@pytest.mark.parametrize("text, key", [
    ('[sets]\nself = "soft"\n', "sets.self"),
    ('[sets]\nsingularity = "penalty"\n', "sets.singularity"),
    ('[contacts]\nchoose = "grid"\n', "contacts.choose"),
    ('[weights]\nforce = -1.0\n', "weights.force"),
    ('[weights]\nforse = 1.0\n', "weights.forse"),
    ('[smoothing]\nsoftmin = 0\n', "smoothing.softmin"),
    ('[smoothing]\ncontact_point_softmin = -1e-3\n', "smoothing.contact_point_softmin"),
    ('[smoothing]\nclearance_curvature = 1\n', "smoothing.clearance_curvature"),
    ('[ipopt]\nprint_level = 5\n', "ipopt.print_level"),
    ('[ipopt]\nhessian_approximation = "bfgs"\n', "ipopt.hessian_approximation"),
    ('[ipopt_retry]\nsb = "no"\n', "ipopt_retry.sb"),
    ('[ipopt_retry]\nmu_init = [1]\n', "ipopt_retry.mu_init"),
    ('colour = "red"\n', "colour"),
    # out of the documented ranges: 116 TiB of samples, an empty sphere set, a sphere set for hours
    ('[smoothing]\nprune_samples = 1e12\n', "smoothing.prune_samples"),
    ('[smoothing]\nprune_samples = 0\n', "smoothing.prune_samples"),
    ('[smoothing]\nprune_samples = 10.5\n', "smoothing.prune_samples"),
    ('[smoothing]\nprune_samples = 3000.0\n', "smoothing.prune_samples"),   # a count, as fixed_pose_combinations
    ('[smoothing]\nsphere_error = 10.0\n', "smoothing.sphere_error"),
    ('[smoothing]\nsphere_error = 1e-4\n', "smoothing.sphere_error"),
    ('[smoothing]\nsphere_fine = 1e-9\n', "smoothing.sphere_fine"),
    ('[smoothing]\nsphere_fine = 0.05\n', "smoothing.sphere_fine"),
    ('[smoothing]\nsoftmin = 0.5\n', "smoothing.softmin"),
    ('[smoothing]\ncontact_point_softmin = 0.02\n', "smoothing.contact_point_softmin"),
    # a soft minimum of 3 mm puts a frozen link pair of the paper instance below its margin: every
    # start Infeasible_Constant_Constraint; a cone ε of 10⁶ holds no force
    ('[smoothing]\nsoftmin = 0.003\n', "smoothing.softmin"),
    ('[smoothing]\ncone_epsilon = 1e6\n', "smoothing.cone_epsilon"),
    ('[smoothing]\ncomplementarity = 1e6\n', "smoothing.complementarity"),
    # the solver chooses contacts by their forces, which quality = "off" leaves out
    ('[contacts]\nchoose = "both"\n[sets]\nquality = "off"\n[weights]\nproximity = 1.0\n', "contacts.choose"),
    # an objective with every term off or weighted 0
    ('[sets]\nquality = "off"\nsingularity = "barrier"\n[weights]\nsingularity = 0.0\n', "weights"),
    ('[weights]\nquality = 0.0\nforce = 0.0\nsingularity = 0.0\n', "weights"),
    # a linear solver Ipopt knows but cannot load here: every solve Invalid_Option
    ('[ipopt]\nlinear_solver = "pardiso"\n', "ipopt.linear_solver"),
    ('[ipopt_retry]\nlinear_solver = "pardiso"\n', "ipopt_retry.linear_solver"),
    # the warm starter's draws at a fixed pose: a whole number from 1 to 10⁶
    ('[warm_start]\nfixed_pose_combinations = 0\n', "warm_start.fixed_pose_combinations"),
    ('[warm_start]\nfixed_pose_combinations = 100.5\n', "warm_start.fixed_pose_combinations"),
    ('[warm_start]\nfixed_pose_combinations = "2048"\n', "warm_start.fixed_pose_combinations"),
    ('[warm_start]\nfixed_pose_combinations = 10000000\n', "warm_start.fixed_pose_combinations"),
    ('[warm_start]\nposes = 4\n', "warm_start.poses"),
    # the solver and the SQP's options (cxopt.nlp.sqp)
    ('[solver]\nmethod = "snopt"\n', "solver.method"),
    ('[solver]\nname = "sqp"\n', "solver.name"),
    ('[sqp]\nmax_iter = 5\n', "sqp"),                        # options of an SQP that never runs
    ('[solver]\nmethod = "sqp"\n[sqp]\nqpsol = "gurobi"\n', "sqp.qpsol"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nmax_itr = 5\n', "sqp.max_itr"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nmax_iter = 2.5\n', "sqp.max_iter"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nmax_iter = -1\n', "sqp.max_iter"),
    ('[solver]\nmethod = "sqp"\n[sqp]\ntol_du = "small"\n', "sqp.tol_du"),
    ('[solver]\nmethod = "sqp"\n[sqp]\ntol_pr = nan\n', "sqp.tol_pr"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nc1 = 1.5\n', "sqp.c1"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nelastic_mode = 1\n', "sqp.elastic_mode"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nconvexify_strategy = "flip"\n', "sqp.convexify_strategy"),
    # CasADi 3.8.2 refuses "NONE" when the solver is made, fails every solve with eigen-*, and a
    # memory of 0 kills the process (SIGFPE)
    ('[solver]\nmethod = "sqp"\n[sqp]\nconvexify_strategy = "NONE"\n', "sqp.convexify_strategy"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nconvexify_strategy = "eigen-clip"\n', "sqp.convexify_strategy"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nconvexify_strategy = "eigen-reflect"\n', "sqp.convexify_strategy"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nmerit_memory = 0\n', "sqp.merit_memory"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nlbfgs_memory = 0\n', "sqp.lbfgs_memory"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nprint_time = true\n', "sqp.print_time"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nprint_iteration = true\n', "sqp.print_iteration"),
    ('[solver]\nmethod = "sqp"\n[sqp]\nqpsol_options = {}\n', "sqp.qpsol_options"),
])
def test_bad_files_name_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FormulationError) as err:
        load_formulation(path)
    assert err.value.key == key and str(path) in str(err.value)


def test_missing_and_unparsable(tmp_path):
    with pytest.raises(FormulationError, match="no such formulation"):
        load_formulation("nonexistent_formulation")
    path = tmp_path / "broken.toml"
    path.write_text("[sets\n")
    with pytest.raises(FormulationError, match="not valid TOML"):
        load_formulation(path)


def test_weights_do_not_change_the_compiled_key():
    base = load_formulation("optimal")
    other = dataclasses.replace(base, weights=dataclasses.replace(base.weights, force=0.5), ipopt={"tol": 1e-4},
                                fixed_pose_combinations=2048)
    assert other.key == base.key
    assert dataclasses.replace(base, self_collision="off").key != base.key


def test_the_settings_key_has_every_setting_and_no_label():
    base = load_formulation("optimal")
    for changed in (dataclasses.replace(base, weights=dataclasses.replace(base.weights, force=0.5)),
                    dataclasses.replace(base, ipopt={**base.ipopt, "tol": 1e-4}),
                    dataclasses.replace(base, quality_floor=0.02), dataclasses.replace(base, self_collision="off"),
                    dataclasses.replace(base, fixed_pose_combinations=2048),
                    dataclasses.replace(base, solver="sqp"), dataclasses.replace(base, solver="sqp", sqp={"max_iter": 9}),
                    dataclasses.replace(base, solver="dense_sqp"), dataclasses.replace(base, fallback="adequate")):
        assert changed.settings_key != base.settings_key
    labels = dataclasses.replace(base, name="other", description="", path=None)
    assert labels.settings_key == base.settings_key


def test_unset_keys_leave_the_settings_key_as_before_they_existed():
    """``fixed_pose_combinations`` unset (``optimal``, ``free_contacts``), the solver left
    Ipopt without ``[sqp]`` options, no ``solver.fallback`` and ``smoothing.singularity_curvature``
    at its default are not hashed: the settings keys, and so the batch files' content digests,
    are those of before the keys."""
    from cxopt.nlp.formulation import _content_hash

    for name in ("optimal", "free_contacts", "adequate"):
        form = load_formulation(name)
        before = {k: v for k, v in dataclasses.asdict(form).items()
                  if k not in ("path", "name", "description", "solver", "sqp", "fallback")
                  and not (k == "fixed_pose_combinations" and v is None)}
        before["smoothing"].pop("singularity_curvature")
        assert form.solver == "ipopt" and not form.sqp and not form.fallback and form.settings_key == _content_hash(before)
    geometry = load_formulation("adequate_geometry")
    assert not geometry.smoothing.singularity_curvature
    on = dataclasses.replace(geometry, smoothing=dataclasses.replace(geometry.smoothing, singularity_curvature=True))
    assert on.key != geometry.key and on.settings_key != geometry.settings_key
    optimal = load_formulation("optimal")            # barrier: no singularity rows, the key as before
    off = dataclasses.replace(optimal, smoothing=dataclasses.replace(optimal.smoothing, singularity_curvature=False))
    assert off.key == optimal.key and off.settings_key == optimal.settings_key


def test_retry_options(tmp_path):
    assert load_formulation("optimal").ipopt_retry["mu_strategy"] == "monotone"
    path = tmp_path / "noretry.toml"
    path.write_text("[ipopt_retry]\n")
    assert load_formulation(path).ipopt_retry == {}            # an empty table: no retry


def test_mesh_options_go_over_the_others(tmp_path):
    form = load_formulation("optimal")
    assert form.ipopt_for(False) == form.ipopt
    assert form.ipopt_for(True) == {**form.ipopt, **form.ipopt_mesh}
    assert form.retry_for(True) == {**form.ipopt_retry, **form.ipopt_retry_mesh}
    assert form.retry_for(False) == form.ipopt_retry
    assert dataclasses.replace(form, ipopt_mesh={}, ipopt_retry_mesh={}).key == form.key
    path = tmp_path / "plain.toml"
    path.write_text("[ipopt]\nmax_iter = 10\n")
    plain = load_formulation(path)
    assert plain.ipopt_for(True) == plain.ipopt_for(False) == {"max_iter": 10}
    path.write_text("[ipopt_mesh]\nprint_level = 5\n")
    with pytest.raises(FormulationError, match="ipopt_mesh.print_level"):
        load_formulation(path)


@pytest.mark.parametrize("text, key, says", [
    ("[ipopt]\nnot_an_ipopt_option = 3\n", "ipopt.not_an_ipopt_option", "not an Ipopt option"),
    ("[ipopt]\ntol = -1\n", "ipopt.tol", "0 < tol <= +inf"),
    ('[ipopt]\nmax_iter = "many"\n', "ipopt.max_iter", "must be a whole number, got 'many'"),
    ("[ipopt]\nmax_iter = 2.5\n", "ipopt.max_iter", "must be a whole number, got 2.5"),
    ('[ipopt]\ntol = "1e-8"\n', "ipopt.tol", "must be a number"),
    ('[ipopt_retry]\nmu_strategy = "nonsense"\n', "ipopt_retry.mu_strategy", "one of monotone, adaptive"),
    ("[ipopt_mesh]\nmu_strategy = 3\n", "ipopt_mesh.mu_strategy", "must be a string"),
    ("[ipopt_retry_mesh]\nmax_iter = -1\n", "ipopt_retry_mesh.max_iter", "0 <= max_iter <= +inf"),
    ("[ipopt]\nmax_iter = false\n", "ipopt.max_iter", "got bool"),           # would run 0 iterations
    # beyond Ipopt's 32-bit integers CasADi wraps (2**40 ran 0 iterations); NaN, inf: no number
    ("[ipopt]\nmax_iter = 1099511627776\n", "ipopt.max_iter", "from -2147483648 to 2147483647"),
    ("[ipopt_retry]\nmax_iter = -2147483649\n", "ipopt_retry.max_iter", "from -2147483648 to 2147483647"),
    ("[ipopt]\nmax_iter = 1" + "0" * 400 + "\n", "ipopt.max_iter", "got an integer of 401 digits"),
    ("[ipopt]\ntol = 1" + "0" * 400 + "\n", "ipopt.tol", "must be a finite number, got an integer of 401 digits"),
    ("[ipopt]\ntol = nan\n", "ipopt.tol", "must be a finite number, got nan"),
    ("[ipopt]\nmax_wall_time = inf\n", "ipopt.max_wall_time", "must be a finite number, got inf"),
    ("[ipopt_retry]\nmu_init = nan\n", "ipopt_retry.mu_init", "must be a finite number"),
    ("[ipopt_mesh]\nbound_push = -inf\n", "ipopt_mesh.bound_push", "must be a finite number"),
    ("[ipopt_retry_mesh]\nobj_scaling_factor = nan\n", "ipopt_retry_mesh.obj_scaling_factor", "finite number"),
    ("[ipopt]\nmu_strategy = nan\n", "ipopt.mu_strategy", "must be a string"),
    ("[weights]\nforce = 1" + "0" * 400 + "\n", "weights.force", "must be a finite number, got an integer of 401"),
], ids=lambda v: v[:40] if isinstance(v, str) else None)
def test_ipopt_options_are_checked_by_ipopt_at_load(tmp_path, capsys, text, key, says):
    """Every option of the four Ipopt tables is tried on Ipopt when the file is read: unknown,
    wrongly typed or out-of-range options name the file and the key, and Ipopt's own complaint
    does not reach stdout."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FormulationError) as err:
        load_formulation(path)
    assert err.value.key == key and says in err.value.problem and str(path) in str(err.value)
    assert capsys.readouterr().out == "" and "0" * 30 not in str(err.value)


def test_a_true_or_false_option_given_in_code_is_rejected():
    from cxopt.nlp.ipopt_check import option_problem

    assert "got false" in option_problem("max_iter", False)              # CasADi would pass 0
    assert 'take "yes" or "no"' in option_problem("warm_start_init_point", True)
    assert option_problem("warm_start_init_point", "yes") is None


def test_every_shipped_ipopt_option_passes_the_check():
    from cxopt.nlp.compile import IPOPT_DEFAULTS
    from cxopt.nlp.ipopt_check import option_problem
    from cxopt.nlp.result import PHASE1_OPTIONS
    from cxopt.pipeline.run import REFINE_OPTIONS

    for name in formulation_names():
        form = load_formulation(name)
        for table in (form.ipopt, form.ipopt_retry, form.ipopt_mesh, form.ipopt_retry_mesh):
            assert all(option_problem(k, v) is None for k, v in table.items())
    for opts in (IPOPT_DEFAULTS, REFINE_OPTIONS, PHASE1_OPTIONS):
        assert all(option_problem(k, v) is None for k, v in opts.items())


def test_a_bad_option_given_in_code_is_a_formulation_error_where_the_solver_is_made():
    """Options that did not come through a file (a Formulation built in code, options of one
    solve) still fail as a FormulationError naming the key, where the Ipopt solver is created."""
    from cxopt.cxspace import CXSpace
    from cxopt.instance import load_instance
    from cxopt.nlp import build_nlp

    inst = load_instance("paper_utah_mit_sphere")
    nlp = build_nlp(inst, "optimal", contacts=["thumb_distal", "index_distal"], jit=False)
    space = CXSpace(inst)
    with pytest.raises(FormulationError) as err:
        nlp.solve(space.point(space.nominal()), {"tol": -1.0})
    assert err.value.key == "options.tol" and "0 < tol" in err.value.problem
    form = dataclasses.replace(load_formulation("optimal"), ipopt={"mu_strategy": "nonsense"})
    with pytest.raises(FormulationError) as err:
        build_nlp(inst, form, jit=False, cache=False)
    assert err.value.key == "ipopt.mu_strategy" and str(form.path) in str(err.value)


def test_the_ends_of_the_smoothing_ranges_and_the_loadable_linear_solvers_load(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text("[smoothing]\nprune_samples = 100000\nsphere_error = 0.00025\nsphere_fine = 0.0001\n"
                    "softmin = 0.001\ncontact_point_softmin = 0\ncone_epsilon = 0.1\ncomplementarity = 0.01\n[ipopt]\nlinear_solver = \"spral\"\n"
                    "[ipopt_retry]\nlinear_solver = \"mumps\"\n")
    f = load_formulation(path)
    assert (f.smoothing.prune_samples, f.ipopt["linear_solver"]) == (100000, "spral")


def test_an_iteration_count_ipopt_never_ran_is_zero():
    from cxopt.nlp.solve import iterations_of

    assert iterations_of({"return_status": "Invalid_Option", "iter_count": -855376272}) == 0
    assert iterations_of({"return_status": "Solve_Succeeded", "iter_count": -3}) == 0
    assert iterations_of({"return_status": "Solve_Succeeded", "iter_count": 12}) == 12


def test_an_hsl_solver_without_its_library_is_the_formulations_error(tmp_path):
    """``linear_solver = "ma57"`` loads (a user may have HSL); without libhsl Ipopt ends
    Invalid_Option, which the solve reports as the formulation file's error, not as failed starts."""
    from cxopt.pipeline import run

    path = tmp_path / "hsl.toml"
    path.write_text((formulations_dir() / "optimal.toml").read_text().replace(
        'hessian_approximation = "exact"', 'hessian_approximation = "exact"\nlinear_solver = "ma57"', 1))
    assert load_formulation(path).ipopt["linear_solver"] == "ma57"
    try:
        run("paper_utah_mit_sphere", path, 1, 0)
    except FormulationError as err:
        assert str(path) in str(err) and "Invalid_Option" in str(err)
    else:
        pytest.skip("HSL's library is installed here: ma57 solves")


def test_options_ipopt_refuses_together_name_the_retry(tmp_path):
    """``mehrotra_algorithm`` needs adaptive μ: the first solve runs, the retry's monotone μ over
    it is refused (Invalid_Option), reported under the file's ``ipopt_retry``."""
    from cxopt.pipeline import run

    path = tmp_path / "meh.toml"
    path.write_text((formulations_dir() / "optimal.toml").read_text().replace(   # optimal's programme
        "max_iter = 100\n", 'max_iter = 1\nmehrotra_algorithm = "yes"\n', 1))
    assert load_formulation(path).ipopt["mehrotra_algorithm"] == "yes"
    with pytest.raises(FormulationError, match=r"meh\.toml: ipopt_retry: Ipopt refused an option .*together"):
        run("paper_utah_mit_sphere", path, 1, 0)


def test_an_hsl_solver_of_the_retry_fails_before_any_solve(tmp_path):
    """The retry's linear solver is used only when a first solve fails: without libhsl a run
    would pass or fail by whether one does. It is probed before any work instead."""
    from cxopt.nlp.ipopt_check import linear_solver_loads
    from cxopt.pipeline.run import Pipeline

    if linear_solver_loads("ma57"):
        pytest.skip("HSL's library is installed here: ma57 solves")
    path = tmp_path / "retry.toml"
    path.write_text((formulations_dir() / "optimal.toml").read_text().replace(
        "max_iter = 150\n", 'max_iter = 150\nlinear_solver = "ma57"\n', 1))
    assert load_formulation(path).ipopt_retry["linear_solver"] == "ma57"
    with pytest.raises(FormulationError, match=r"retry\.toml: ipopt_retry\.linear_solver: 'ma57' needs HSL's library"):
        Pipeline("paper_utah_mit_sphere", path, 1, 0)
