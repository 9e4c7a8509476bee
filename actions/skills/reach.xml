<root BTCPP_format="4" main_tree_to_execute="Reach">
  <include path="common.xml" />
  <!-- Reach the target: a final node by the selection, optionally corrected by the local
       Jacobian and pushed on through the target, a path to it, then act and classify. -->
  <BehaviorTree ID="Reach">
    <Sequence name="Reach">
      <ObserveScene name="ObserveScene" />
      <SelectTarget name="SelectTarget" label="{target}" />
      <ChooseFinalNode name="RandomFinalNode" mode="random" _skipIf="selection != 'random'" />
      <SelectCandidates name="SelectCandidates" _skipIf="selection == 'random'" />
      <AvoidObstacles name="AvoidObstacles" _skipIf="selection == 'random' || !avoid_obstacles" />
      <ChooseFinalNode name="RandomCandidate" mode="random_candidate" _skipIf="selection != 'candidates'" />
      <ChooseFinalNode name="ChooseByFeature" mode="feature" _skipIf="selection != 'nearest'" />
      <CorrectWithJacobian name="CorrectWithJacobian" _skipIf="!jacobian" />
      <PlanPath name="PlanPath" avoid_obstacles="{avoid_obstacles}" _skipIf="selection != 'random'" />
      <PlanPath name="PlanPath" avoid_target="true" avoid_obstacles="{avoid_obstacles}" _skipIf="selection == 'random'" />
      <PushThrough name="PushThrough" _skipIf="!push" />
      <SubTree ID="ActAndClassify" _autoremap="true" />
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Reach">
      <input_port name="selection" type="std::string" default="random">random: a random node; candidates: a random one of the learned candidates; nearest: the candidate the learned centre feature ranks first</input_port>
      <input_port name="jacobian" type="bool" default="false">correct the final pose by the local Jacobian</input_port>
      <input_port name="push" type="bool" default="false">carry the final motion on through the target by the learned length (beyond the paper)</input_port>
      <input_port name="avoid_obstacles" type="bool" default="false">keep the final node's hand and the path off the other objects seen at home (beyond the paper)</input_port>
      <input_port name="target" type="std::string">the label of the object to reach (left out: the largest in view)</input_port>
      <input_port name="retries" type="int" default="12">how many times the motion may be repeated after an occlusion</input_port>
    </SubTree>
    <Action ID="AvoidObstacles" />
    <Action ID="ChooseFinalNode">
      <input_port name="mode" type="std::string" default="random">random: any node of the graph; random_candidate: any candidate; feature: the candidate the learned centre feature ranks first; allowed: random, random_candidate, feature</input_port>
    </Action>
    <Action ID="CorrectWithJacobian" />
    <Action ID="ObserveScene" />
    <Action ID="PlanPath">
      <input_port name="avoid_target" type="bool" default="false">leave out the non-final edges whose swept hand meets the target; allowed: true, false</input_port>
      <input_port name="avoid_obstacles" type="bool" default="false">leave out the edges whose swept hand meets another object seen at home (beyond the paper); allowed: true, false</input_port>
    </Action>
    <Action ID="PushThrough" />
    <Action ID="SelectCandidates" />
    <Action ID="SelectTarget">
      <input_port name="label" type="std::string">the label of the object to reach (left out: the largest object in view); allowed: text (or left out)</input_port>
    </Action>
  </TreeNodesModel>
</root>
