"""Table 2's configurations (srssis.bench.outer.configs_of): the client-sun one only where the
scene has a sun the client draws."""

from types import SimpleNamespace

from srssis.bench import outer
from srssis.render import sun


def _sampler(*kinds):
    return SimpleNamespace(scene=SimpleNamespace(lights=[SimpleNamespace(kind=k) for k in kinds]))


def test_a_scene_with_one_sun_gets_the_client_sun_configuration_too():
    configs = outer.configs_of(_sampler("point", "directional"))
    assert list(configs) == [*outer.CONFIGS, outer.SUN_CONFIG]
    assert configs[outer.SUN_CONFIG] == (next(iter(outer.CONFIGS.values())), sun.CLIENT)
    assert all(mode == sun.SAMPLE for name, (_, mode) in configs.items() if name != outer.SUN_CONFIG)


def test_no_sun_or_two_suns_keep_the_papers_configurations():
    for kinds in [("point",), ("directional", "directional")]:
        assert list(outer.configs_of(_sampler(*kinds))) == list(outer.CONFIGS)
