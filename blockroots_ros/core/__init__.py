"""Pure numerical core of blockroots_ros: no ROS imports anywhere below here."""

from .armax import ArmaxModel, InnovationsForm, relative_parameter_error, theta_size
from .armax_data import (
    ArmaxData,
    example2_data,
    example2_model,
    simulate_armax_snr,
    simulate_switched,
)
from .armax_fit import ArmaxFitResult, armax_loss, fit_armax, hannan_rissanen
from .canonical_forms import (
    CanonicalForm,
    block_controllable_form,
    block_observable_form,
    controllability_transform,
    observability_transform,
    observable_form_coefficients,
    observable_realization,
)
from .exceptions import (
    ConjugatePairError,
    ConvergenceWarning,
    DesignError,
    DivergedError,
    FalseAlarmWarning,
    IllConditionedWarning,
    InsufficientDataError,
    NonFiniteError,
    NotBlockControllableError,
    NotBlockObservableError,
    NotRealError,
    ConfigError,
    McapFileError,
    ParameterError,
    ShapeError,
    SingularVandermondeError,
    StepOrderError,
    UnstableRootsError,
    WrongTypeError,
)
from .identifiability import ParameterErrorBound, instability_evidence, parameter_error_bound
from .kalman import KalmanFilter, KalmanGain, kalman_gain
from .polynomial_filter import (
    inverse_polynomial_filter,
    polynomial_filter,
    spectral_radius,
)
from .recursive_armax import RecursiveArmax
from .plant_change import (ChangeDetector, check_change_threshold, false_alarm_probability,
                           refit_after_change)
from .signals import noise_scale_for_snr, prbs
from .whiteness import WhitenessResult, whiteness_test
from .matrix_polynomial import (
    block_companion,
    block_vandermonde,
    evaluate_left,
    evaluate_right,
    latent_roots,
    monic_coefficients,
)
from .placement import block_transpose, feedback_gain, feedforward_gain, observer_gain
from .placement import pole_distance
from .solvents import (
    check_stable,
    group_eigenvalues,
    solvent,
    solvent_eigenvalues,
    solvents_from_eigenvalues,
)
from .solvent_design import SolventChoice, choose_solvents, minimum_gain_solvents, robust_solvents
from .desired_roots import DesiredRoots
from .block_observer import AdaptiveBlockObserver
from .block_root_controller import BlockRootController, Design, check_max_gain_norm
from .estimator_status import EstimatorStatus
from .self_tuning import SelfTuningController
from .anfis import Anfis
from .anfis_identifier import AnfisArmax
from .state_space_plant import (
    PlantSwitch,
    StateSpacePlant,
    innovations_armax,
    noise_for_snr,
    zero_order_hold,
)
from .plant_variants import robot_variant
from .plants import armax_example, armax_plant, jet, make_plant, two_link_robot
from .plant_files import load_plant_file, plant_from_config
from .simulation import SimulationRecord, simulate, square_wave, summarize

__all__ = [
    'ArmaxModel',
    'InnovationsForm',
    'relative_parameter_error',
    'theta_size',
    'ArmaxData',
    'example2_data',
    'example2_model',
    'simulate_armax_snr',
    'simulate_switched',
    'ArmaxFitResult',
    'armax_loss',
    'fit_armax',
    'hannan_rissanen',
    'inverse_polynomial_filter',
    'polynomial_filter',
    'spectral_radius',
    'RecursiveArmax',
    'check_change_threshold',
    'false_alarm_probability',
    'ChangeDetector',
    'refit_after_change',
    'check_max_gain_norm',
    'noise_scale_for_snr',
    'prbs',
    'WhitenessResult',
    'whiteness_test',
    'CanonicalForm',
    'block_controllable_form',
    'block_observable_form',
    'controllability_transform',
    'observability_transform',
    'observable_form_coefficients',
    'observable_realization',
    'ConjugatePairError',
    'ConvergenceWarning',
    'DesignError',
    'DivergedError',
    'FalseAlarmWarning',
    'IllConditionedWarning',
    'InsufficientDataError',
    'NonFiniteError',
    'NotBlockControllableError',
    'NotBlockObservableError',
    'NotRealError',
    'ConfigError',
    'McapFileError',
    'ParameterError',
    'ShapeError',
    'SingularVandermondeError',
    'StepOrderError',
    'UnstableRootsError',
    'WrongTypeError',
    'ParameterErrorBound',
    'parameter_error_bound',
    'instability_evidence',
    'KalmanFilter',
    'KalmanGain',
    'kalman_gain',
    'block_companion',
    'block_vandermonde',
    'evaluate_left',
    'evaluate_right',
    'latent_roots',
    'monic_coefficients',
    'block_transpose',
    'pole_distance',
    'feedback_gain',
    'feedforward_gain',
    'observer_gain',
    'check_stable',
    'group_eigenvalues',
    'solvent',
    'solvent_eigenvalues',
    'solvents_from_eigenvalues',
    'SolventChoice',
    'choose_solvents',
    'minimum_gain_solvents',
    'robust_solvents',
    'DesiredRoots',
    'AdaptiveBlockObserver',
    'BlockRootController',
    'Design',
    'EstimatorStatus',
    'SelfTuningController',
    'Anfis',
    'AnfisArmax',
    'PlantSwitch',
    'StateSpacePlant',
    'innovations_armax',
    'noise_for_snr',
    'armax_example',
    'armax_plant',
    'jet',
    'load_plant_file',
    'make_plant',
    'plant_from_config',
    'robot_variant',
    'two_link_robot',
    'zero_order_hold',
    'SimulationRecord',
    'simulate',
    'square_wave',
    'summarize',
]
