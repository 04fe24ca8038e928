/* Prints the size of every struct the plugin's table passes, and the offset of each field, under
 * the names the C# binding uses ("RangeMeasurement 56", "RangeMeasurement.Range 32"). The C#
 * binding's test compares them with Marshal.SizeOf / Marshal.OffsetOf, so a binding struct that
 * drifts from the header fails a test instead of corrupting memory.
 *   struct_layout [OUTPUT_FILE]   (default: standard output) */
#include <comocap/comocap_plugin.h>
#include <stdio.h>

#define SIZE(cs, c) printf("%s %u\n", cs, (unsigned)sizeof(c))
#define FIELD(cs, c, csfield, cfield) printf("%s.%s %u\n", cs, csfield, (unsigned)offsetof(c, cfield))

int main(int argc, char** argv) {
  if (argc == 2 && freopen(argv[1], "w", stdout) == NULL) {
    perror(argv[1]);
    return 1;
  }
  SIZE("UserInfo", comocap_user_info);
  FIELD("UserInfo", comocap_user_info, "UserId", user_id);
  FIELD("UserInfo", comocap_user_info, "Name", name);
  SIZE("TransceiverInfo", comocap_transceiver_info);
  FIELD("TransceiverInfo", comocap_transceiver_info, "TransceiverId", transceiver_id);
  FIELD("TransceiverInfo", comocap_transceiver_info, "Name", name);
  FIELD("TransceiverInfo", comocap_transceiver_info, "Position", position);
  FIELD("TransceiverInfo", comocap_transceiver_info, "PositionSigma", position_sigma);
  SIZE("TrackerConfig", comocap_tracker_config);
  FIELD("TrackerConfig", comocap_tracker_config, "Method", method);
  FIELD("TrackerConfig", comocap_tracker_config, "ProcessNoiseQ", process_noise_q);
  FIELD("TrackerConfig", comocap_tracker_config, "GroupWindow", group_window);
  FIELD("TrackerConfig", comocap_tracker_config, "MaxPending", max_pending);
  FIELD("TrackerConfig", comocap_tracker_config, "InitialPositionSigma", initial_position_sigma);
  FIELD("TrackerConfig", comocap_tracker_config, "InitialVelocitySigma", initial_velocity_sigma);
  FIELD("TrackerConfig", comocap_tracker_config, "Structure", structure);
  FIELD("TrackerConfig", comocap_tracker_config, "Threads", threads);
  FIELD("TrackerConfig", comocap_tracker_config, "MaxReferenceUsers", max_reference_users);
  SIZE("RangeMeasurement", comocap_range_measurement);
  FIELD("RangeMeasurement", comocap_range_measurement, "Next", next);
  FIELD("RangeMeasurement", comocap_range_measurement, "Time", time);
  FIELD("RangeMeasurement", comocap_range_measurement, "FromId", from_id);
  FIELD("RangeMeasurement", comocap_range_measurement, "ToId", to_id);
  FIELD("RangeMeasurement", comocap_range_measurement, "Range", range);
  FIELD("RangeMeasurement", comocap_range_measurement, "Sigma", sigma);
  FIELD("RangeMeasurement", comocap_range_measurement, "Flags", flags);
  SIZE("PositionFix", comocap_position_fix);
  FIELD("PositionFix", comocap_position_fix, "TransceiverId", transceiver_id);
  FIELD("PositionFix", comocap_position_fix, "Position", position);
  FIELD("PositionFix", comocap_position_fix, "Covariance", covariance);
  SIZE("TransceiverState", comocap_transceiver_state);
  FIELD("TransceiverState", comocap_transceiver_state, "UserId", user_id);
  FIELD("TransceiverState", comocap_transceiver_state, "Initialised", initialised);
  FIELD("TransceiverState", comocap_transceiver_state, "Position", position);
  FIELD("TransceiverState", comocap_transceiver_state, "Velocity", velocity);
  FIELD("TransceiverState", comocap_transceiver_state, "PositionCovariance", position_covariance);
  SIZE("RelativePosition", comocap_relative_position);
  FIELD("RelativePosition", comocap_relative_position, "Offset", offset);
  FIELD("RelativePosition", comocap_relative_position, "Covariance", covariance);
  SIZE("StepDiagnostics", comocap_step_diagnostics);
  FIELD("StepDiagnostics", comocap_step_diagnostics, "Offered", offered);
  FIELD("StepDiagnostics", comocap_step_diagnostics, "NisMean", nis_mean);
  FIELD("StepDiagnostics", comocap_step_diagnostics, "TotalGated", total_gated);
  SIZE("UserStatus", comocap_user_status);
  FIELD("UserStatus", comocap_user_status, "Flags", flags);
  FIELD("UserStatus", comocap_user_status, "UnobservableAxis", unobservable_axis);
  FIELD("UserStatus", comocap_user_status, "NisMean", nis_mean);
  SIZE("InboxConfig", comocap_plugin_inbox_config);
  FIELD("InboxConfig", comocap_plugin_inbox_config, "Capacity", capacity);
  SIZE("InboxStats", comocap_plugin_inbox_stats);
  FIELD("InboxStats", comocap_plugin_inbox_stats, "Refused", refused);
  FIELD("InboxStats", comocap_plugin_inbox_stats, "LastRefusal", last_refusal);
  FIELD("InboxStats", comocap_plugin_inbox_stats, "HighWater", high_water);
  SIZE("SimOptions", comocap_sim_options);
  FIELD("SimOptions", comocap_sim_options, "Layout", layout);
  FIELD("SimOptions", comocap_sim_options, "PlacementPath", placement_path);
  FIELD("SimOptions", comocap_sim_options, "RateHz", rate_hz);
  FIELD("SimOptions", comocap_sim_options, "Seed", seed);
  FIELD("SimOptions", comocap_sim_options, "ContactDistance", contact_distance);
  FIELD("SimOptions", comocap_sim_options, "Timing", timing);
  FIELD("SimOptions", comocap_sim_options, "SpeedOfSound", speed_of_sound);
  FIELD("SimOptions", comocap_sim_options, "DropoutProbability", dropout_probability);
  FIELD("SimOptions", comocap_sim_options, "PaperOcclusion", paper_occlusion);
  FIELD("SimOptions", comocap_sim_options, "Headset", headset);
  SIZE("SimInfo", comocap_sim_info);
  FIELD("SimInfo", comocap_sim_info, "Users", users);
  FIELD("SimInfo", comocap_sim_info, "Cycles", cycles);
  FIELD("SimInfo", comocap_sim_info, "RateHz", rate_hz);
  FIELD("SimInfo", comocap_sim_info, "AlignmentShift", alignment_shift);
  FIELD("SimInfo", comocap_sim_info, "ApproachAxis", approach_axis);
  SIZE("SimTruth", comocap_sim_truth);
  FIELD("SimTruth", comocap_sim_truth, "TransceiverId", transceiver_id);
  FIELD("SimTruth", comocap_sim_truth, "UserId", user_id);
  FIELD("SimTruth", comocap_sim_truth, "Position", position);
  /* The binding reads 1.0 as NativeTable and the 1.1 group as NativeSimGroup right after it. */
  printf("NativeTable %u\n", (unsigned)COMOCAP_PLUGIN_API_SIZE_1_0);
  printf("NativeSimGroup %u\n", (unsigned)(COMOCAP_PLUGIN_API_SIZE_1_1 - COMOCAP_PLUGIN_API_SIZE_1_0));
  printf("NativeSimGroup.SimScenarioCreateBvh %u\n",
         (unsigned)(offsetof(comocap_plugin_api, sim_scenario_create_bvh) - COMOCAP_PLUGIN_API_SIZE_1_0));
  printf("NativeSimGroup.SimScenarioGetTruth %u\n",
         (unsigned)(offsetof(comocap_plugin_api, sim_scenario_get_truth) - COMOCAP_PLUGIN_API_SIZE_1_0));
  printf("NativeSimGroup.SimScenarioJointName %u\n",
         (unsigned)(offsetof(comocap_plugin_api, sim_scenario_joint_name) - COMOCAP_PLUGIN_API_SIZE_1_0));
  FIELD("NativeTable", comocap_plugin_api, "GetVersion", get_version);
  FIELD("NativeTable", comocap_plugin_api, "TrackerCreate", tracker_create);
  FIELD("NativeTable", comocap_plugin_api, "TrackerGetUserStatus", tracker_get_user_status);
  FIELD("NativeTable", comocap_plugin_api, "InboxCreate", inbox_create);
  FIELD("NativeTable", comocap_plugin_api, "InboxLastError", inbox_last_error);
  return fclose(stdout) == 0 ? 0 : 1;
}
